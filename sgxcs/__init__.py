"""sgxcs: Socially Guided XCS (Najar, Sigaud & Chetouani, GECCO 2015) and the XCS it stands on.

Names are loaded on first use, so ``import sgxcs`` stays fast (the compiled XCS routines load
with ``sgxcs.XCS``).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

from ._cache import drop_stale_cache  # noqa: E402  (before any compiled routine is loaded)

drop_stale_cache()

_LAZY = {
    "XCS": "sgxcs.xcs",
    "Rule": "sgxcs.rules",
    "format_rules": "sgxcs.rules",
    "XCSConfig": "sgxcs.config",
    "Prediction": "sgxcs.protocols",
    "Model": "sgxcs.protocols",
    "Contingency": "sgxcs.protocols",
    "CountContingency": "sgxcs.contingency",
    "SociallyGuidedAgent": "sgxcs.agent",
    "AgentConfig": "sgxcs.agent",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sgxcs' has no attribute {name!r}")
