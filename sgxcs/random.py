"""The random generator of one XCS: xoshiro256** (Blackman & Vigna 2018) over a uint64[4] state.

Compiled routines draw from it directly. A ``numpy.random.Generator`` passed into compiled code
costs ~8 µs a call to unbox, more than a whole XCS step, so each XCS owns one of these small
state arrays instead, seeded from the run's seed through ``numpy.random.SeedSequence``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_MASK = (1 << 64) - 1


def new_state(seed: int | None) -> np.ndarray:
    """A fresh generator state from ``seed`` (None: from the OS's entropy)."""
    state = np.random.SeedSequence(seed).generate_state(4, dtype=np.uint64)
    if not state.any():  # the one state xoshiro cannot leave
        state[0] = 1
    return state


def state_to_list(state: np.ndarray) -> list[int]:
    return [int(v) for v in state]


def state_from_list(values: object) -> np.ndarray:
    """Parse a saved state; refuses anything but four 64-bit unsigned integers, not all zero."""
    if (
        not isinstance(values, list)
        or len(values) != 4
        or not all(isinstance(v, int) and 0 <= v <= _MASK for v in values)
        or not any(values)
    ):
        raise ValueError(f"random state {values!r}: expected 4 unsigned 64-bit ints, not all 0")
    return np.array(values, dtype=np.uint64)


@njit(cache=True)
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_u64(s: np.ndarray) -> np.uint64:
    """The next 64-bit output; advances the state in place."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@njit(cache=True)
def uniform(s: np.ndarray) -> float:
    """A float in [0, 1) with 53 random bits."""
    return float(next_u64(s) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def below(s: np.ndarray, n: int) -> int:
    """An integer uniform in 0 .. n-1 (n >= 1)."""
    return min(int(uniform(s) * n), n - 1)


@njit(cache=True)
def normal(s: np.ndarray) -> float:
    """A standard normal draw (Box-Muller, from two uniforms)."""
    u1 = 1.0 - uniform(s)  # in (0, 1]: log(u1) is finite
    u2 = uniform(s)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
