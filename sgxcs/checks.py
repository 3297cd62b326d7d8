"""Input checks shared by the models: clear errors that name the bad value."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any


def finite(value: Any, what: str) -> float:
    """``value`` as a float; a NaN or infinite value is refused, naming ``what``."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{what} {value!r} is not finite; expected a real number")
    return v


def known_fields(cls: type, values: Mapping[str, Any], what: str) -> None:
    """Refuse keys of ``values`` that are not fields of the dataclass ``cls``, naming them."""
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown {what}(s) {unknown}; expected some of {sorted(known)}")
