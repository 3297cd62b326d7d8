"""neural: torch / TorchRL models behind the SGXCS protocols (``sgxcs.protocols``).

- ``DQN`` (``neural.dqn``): the task model; MLP, target network, TorchRL replay buffer; its
  ``learn_target`` takes the social bootstrap of Algorithm 1.
- ``SocialMLP`` (``neural.social``): the social model; signal bits -> value per action (the
  immediate reward in the agent's ``reward`` mode, state-action values in ``qvalue`` mode).
- ``LearnedContingency`` (``neural.contingency``): an MLP over task-state bits with a softmax over
  the signals seen, trained online; None for a state unlike any observed one.

Names load on first use: ``import neural`` does not import torch (``neural.dqn`` and the other
submodules do).
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "DQN": "neural.dqn",
    "DQNParams": "neural.dqn",
    "SocialMLP": "neural.social",
    "SocialMLPParams": "neural.social",
    "LearnedContingency": "neural.contingency",
    "LearnedContingencyParams": "neural.contingency",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'neural' has no attribute {name!r}")
