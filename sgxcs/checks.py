"""Input checks shared by the models: clear errors that name the bad value."""

from __future__ import annotations

import dataclasses
import math
import operator
import types
import typing
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

#: Largest reward magnitude a model accepts. Every model's arithmetic stays finite under it:
#: a return of up to 1e4 such rewards is 1e19, whose square (1e38) is still below float32's
#: largest value (3.4e38, the neural models) and far below float64's (1.8e308, XCS and the
#: Q-table), so no prediction, error or squared TD error can overflow to inf and turn NaN.
REWARD_LIMIT = 1e15
#: Largest magnitude of a learned value a loaded file may hold (a prediction, an error, a
#: Q-value): the return of 1e4 rewards at ``REWARD_LIMIT`` (the bound reasoned with above).
VALUE_LIMIT = 1e19
#: Largest counter a loaded file may hold (a model's time, a classifier's experience, time stamp
#: or uid, a count of updates): exact in float64 and far below int64's 2**63, so compiled code
#: can keep counting from it for ~10**15 more steps without overflowing.
COUNT_LIMIT = 2**53


def is_real(value: Any) -> bool:
    """Whether ``value`` is a finite real number: an int or float, not a bool, not NaN or
    infinite, and (an int) within float64's range (``math.isfinite(10**400)`` would raise)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def shown(value: Any, limit: int = 80) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters (a hand-edited file may hold a
    huge or deeply nested value, whose whole repr would flood the one-line error)."""
    try:
        text = repr(value)
    except RecursionError:
        text = f"<a deeply nested {type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def count(value: Any, what: str, minimum: int = 0) -> int:
    """``value`` as an int in ``minimum .. COUNT_LIMIT`` (a counter read from a file), else
    ValueError naming ``what`` and the range."""
    n = integer(value, what, minimum)
    if n > COUNT_LIMIT:
        raise ValueError(f"{what}={shown(value)} is out of range; expected at most 2**53")
    return n


def bounded(value: Any, what: str, low: float, high: float) -> float:
    """``value`` as a float in ``[low, high]`` (a real number, not a bool or a string: a value
    read from a file), else ValueError naming ``what`` and the range."""
    v = float(value) if is_real(value) else math.nan
    if not low <= v <= high:
        raise ValueError(
            f"{what}={shown(value)} is invalid; expected a real number in [{low:g}, {high:g}]"
        )
    return v


def finite(value: Any, what: str) -> float:
    """``value`` as a float; a NaN or infinite value is refused, naming ``what``."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{what} {value!r} is not finite; expected a real number")
    return v


def bounded_reward(value: Any, what: str = "reward") -> float:
    """``value`` as a float with ``|value| <= REWARD_LIMIT``; anything else (NaN, inf, 1e308,
    a non-number) is refused, naming ``what`` and the bound."""
    if value.__class__ is float and -REWARD_LIMIT <= value <= REWARD_LIMIT:
        return value  # the common case (NaN fails the comparison), checked in one line
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} {value!r} is not a number; expected a real number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what} {value!r} is not finite; expected a real number")
    if abs(v) > REWARD_LIMIT:
        raise ValueError(
            f"{what} {value!r} is out of range; expected a magnitude at most {REWARD_LIMIT:g} "
            "(larger ones overflow the models' squared errors)"
        )
    return v


def integer(value: Any, what: str, minimum: int | None = None) -> int:
    """``value`` as an int (an integral float such as ``2.0`` is accepted; ``2.7``, bools and
    strings are not), at least ``minimum`` when given; else ValueError naming ``what``."""
    expected = "an integer" if minimum is None else f"an integer >= {minimum}"
    if isinstance(value, bool):
        raise ValueError(f"{what}={shown(value)} is invalid; expected {expected}")
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        n = int(value)
    else:
        try:
            n = operator.index(value)
        except TypeError:
            raise ValueError(f"{what}={shown(value)} is invalid; expected {expected}") from None
    if minimum is not None and n < minimum:
        raise ValueError(f"{what}={shown(value)} is invalid; expected {expected}")
    return n


def known_fields(cls: type, values: Mapping[str, Any], what: str) -> None:
    """Refuse keys of ``values`` that are not fields of the dataclass ``cls``, naming them."""
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown {what}(s) {unknown}; expected some of {sorted(known)}")


def _accepts(annotation: Any, value: Any) -> bool | None:
    """Does ``value`` fit the type ``annotation``? None when the annotation is not a plain
    scalar type this check understands (then nothing is refused)."""
    if annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        verdicts = [_accepts(a, value) for a in typing.get_args(annotation)]
        return None if None in verdicts else any(verdicts)
    if annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    return None


def typed_fields(cls: type, values: Mapping[str, Any], what: str) -> None:
    """Refuse unknown keys (as ``known_fields``) and values whose type does not fit the field's
    annotation (``gamma="abc"`` for a float field), naming the key, the value and the type.
    Fields annotated otherwise than with bool, int, float, str, None or unions of them are not
    type-checked here (their class checks them)."""
    known_fields(cls, values, what)
    hints = typing.get_type_hints(cls)
    for key, value in values.items():
        annotation = hints.get(key, Any)
        if _accepts(annotation, value) is False:
            name = getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")
            raise ValueError(f"{what} {key}={value!r} is invalid; expected {name}")


def generator_from_state(state: Any, what: str) -> np.random.Generator:
    """A numpy Generator restored from a saved ``bit_generator.state`` (a PCG64 state, as
    ``default_rng`` makes); anything else is refused naming ``what``."""
    ok = (
        isinstance(state, dict) and state.get("bit_generator") == "PCG64"
        and isinstance(state.get("state"), dict)
        and all(isinstance(state["state"].get(k), int) and not isinstance(state["state"][k], bool)
                and 0 <= state["state"][k] < 2**128 for k in ("state", "inc"))
        and isinstance(state.get("has_uint32"), int) and state["has_uint32"] in (0, 1)
        and isinstance(state.get("uinteger"), int) and 0 <= state["uinteger"] < 2**32
    )  # fmt: skip
    import numpy as np  # here: the other checks need no numpy

    rng = np.random.default_rng()
    if ok:
        try:
            rng.bit_generator.state = state
        except (TypeError, ValueError, OverflowError, KeyError):
            ok = False
    if not ok:
        raise ValueError(f"{what} {shown(state)}: expected a numpy PCG64 generator state")
    return rng
