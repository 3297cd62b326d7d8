"""Argument checks shared by the envs: clear errors naming the bad value and what was expected."""

from __future__ import annotations

import operator
from typing import Any

import numpy as np


def check_int(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools refused), else ValueError."""
    try:
        if isinstance(value, bool):
            raise TypeError
        n = operator.index(value)
    except TypeError:
        raise ValueError(
            f"{name}={value!r} is not valid; expected an integer >= {minimum}"
        ) from None
    if n < minimum:
        raise ValueError(f"{name}={n} is not valid; expected an integer >= {minimum}")
    return n


def check_probability(name: str, value: Any) -> float:
    """``value`` as a float in [0, 1] (NaN refused), else ValueError."""
    try:
        p = float(value)
    except (TypeError, ValueError):
        p = float("nan")
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"{name}={value!r} is not valid; expected a probability in [0, 1]")
    return p


def check_render_mode(render_mode: str | None, supported: list[str]) -> str | None:
    """``render_mode`` if None or in ``supported``, else ValueError."""
    if render_mode is not None and render_mode not in supported:
        raise ValueError(
            f"render_mode={render_mode!r} is not supported; expected None or one of {supported}"
        )
    return render_mode


def check_bool(name: str, value: Any) -> bool:
    """``value`` if it is a bool (numpy bools included), else ValueError."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name}={value!r} is not valid; expected True or False")
    return bool(value)


def valid_action(action: Any, space: Any) -> bool:
    """``space.contains(action)`` for a Discrete space, without its cost on plain integers."""
    if isinstance(action, (int, np.integer)) and not isinstance(action, bool):
        return space.start <= action < space.start + space.n
    return bool(space.contains(action))
