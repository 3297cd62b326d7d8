"""Input checks shared by the models: clear errors that name the bad value."""

from __future__ import annotations

import math
from typing import Any


def finite(value: Any, what: str) -> float:
    """``value`` as a float; a NaN or infinite value is refused, naming ``what``."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{what} {value!r} is not finite; expected a real number")
    return v
