"""The population [P] as a struct of arrays, and the compiled routines that read and reshape it.

Row i of every array is one macro-classifier. Conditions are ternary over bit strings, stored as
int8 with 0, 1 and ``DONT_CARE`` (2, printed '#'). Rows ``0 .. n_macro-1`` are live; removing a row
moves the last live row into its place, so the live rows stay contiguous.

The compiled routines take the population as one tuple (``Population.arrays``) so their signatures
stay short; ``meta`` holds ``[n_macro, n_micro, version]`` where ``version`` grows whenever rows are
added, removed or moved (index sets such as [M] are stale after that).
"""

from __future__ import annotations

import numpy as np
from numba import njit

DONT_CARE = 2
META_MACRO, META_MICRO, META_VERSION = 0, 1, 2


class Population:
    """The classifiers of one XCS: condition, action, prediction p, error ε, fitness F,
    action-set size estimate as, experience exp, time stamp ts, numerosity num."""

    def __init__(self, n_inputs: int, n_actions: int, capacity: int):
        self.n_inputs = int(n_inputs)
        self.n_actions = int(n_actions)
        self.capacity = int(capacity)
        self.cond = np.zeros((capacity, n_inputs), dtype=np.int8)
        self.act = np.zeros(capacity, dtype=np.int64)
        self.pred = np.zeros(capacity, dtype=np.float64)
        self.err = np.zeros(capacity, dtype=np.float64)
        self.fit = np.zeros(capacity, dtype=np.float64)
        self.aset = np.zeros(capacity, dtype=np.float64)
        self.exp = np.zeros(capacity, dtype=np.int64)
        self.ts = np.zeros(capacity, dtype=np.int64)
        self.num = np.zeros(capacity, dtype=np.int64)
        self.meta = np.zeros(3, dtype=np.int64)

    @property
    def arrays(self) -> tuple:
        """The tuple every compiled routine takes, in this fixed order."""
        return (
            self.cond, self.act, self.pred, self.err, self.fit, self.aset,
            self.exp, self.ts, self.num, self.meta,
        )  # fmt: skip

    @property
    def n_macro(self) -> int:
        return int(self.meta[META_MACRO])

    @property
    def n_micro(self) -> int:
        return int(self.meta[META_MICRO])

    @property
    def version(self) -> int:
        return int(self.meta[META_VERSION])

    def column(self, name: str) -> np.ndarray:
        """A view of the live rows of one array (``cond``, ``pred``, ``num``, ...)."""
        return getattr(self, name)[: self.n_macro]

    def add(
        self, condition: np.ndarray, action: int, prediction: float, error: float,
        fitness: float, aset: float = 1.0, experience: int = 0, timestamp: int = 0,
        numerosity: int = 1,
    ) -> int:  # fmt: skip
        """Append one macro-classifier as it is (no merging); returns its row."""
        if self.n_macro >= self.capacity:
            raise RuntimeError(f"population capacity {self.capacity} exceeded")
        cond = np.asarray(condition, dtype=np.int8)
        if cond.shape != (self.n_inputs,):
            raise ValueError(f"condition of shape {cond.shape}; expected ({self.n_inputs},)")
        return int(
            append(self.arrays, cond, int(action), float(prediction), float(error),
                   float(fitness), float(aset), int(experience), int(timestamp),
                   int(numerosity))
        )  # fmt: skip


@njit(cache=True)
def matches(cond: np.ndarray, i: int, x: np.ndarray) -> bool:
    """Does the condition of row i match the input x?"""
    for j in range(x.shape[0]):
        c = cond[i, j]
        if c != DONT_CARE and c != x[j]:
            return False
    return True


@njit(cache=True)
def match_set(P, x: np.ndarray) -> np.ndarray:
    """[M]: the rows whose condition matches x, in row order."""
    cond = P[0]
    n = P[9][META_MACRO]
    out = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        if matches(cond, i, x):
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True)
def action_set(P, mset: np.ndarray, action: int) -> np.ndarray:
    """[A]: the members of [M] that advocate ``action``."""
    act = P[1]
    out = np.empty(mset.shape[0], dtype=np.int64)
    k = 0
    for i in mset:
        if act[i] == action:
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True)
def append(P, cond_row, action, p, e, f, a_s, experience, timestamp, numerosity) -> int:
    """Add a macro-classifier at the end of the live rows; returns its row."""
    cond, act, pred, err, fit, aset, exp, ts, num, meta = P
    i = meta[META_MACRO]
    cond[i, :] = cond_row
    act[i] = action
    pred[i] = p
    err[i] = e
    fit[i] = f
    aset[i] = a_s
    exp[i] = experience
    ts[i] = timestamp
    num[i] = numerosity
    meta[META_MACRO] += 1
    meta[META_MICRO] += numerosity
    meta[META_VERSION] += 1
    return i


@njit(cache=True)
def remove(P, i: int) -> int:
    """Remove row i whole (all its micro-classifiers); the last row moves into its place.

    Returns the row that moved (now at i), or -1 when i was the last row.
    """
    cond, act, pred, err, fit, aset, exp, ts, num, meta = P
    last = meta[META_MACRO] - 1
    meta[META_MICRO] -= num[i]
    meta[META_MACRO] = last
    meta[META_VERSION] += 1
    if i == last:
        return -1
    cond[i, :] = cond[last, :]
    act[i] = act[last]
    pred[i] = pred[last]
    err[i] = err[last]
    fit[i] = fit[last]
    aset[i] = aset[last]
    exp[i] = exp[last]
    ts[i] = ts[last]
    num[i] = num[last]
    return last


@njit(cache=True)
def find_identical(P, cond_row: np.ndarray, action: int) -> int:
    """The row with exactly this condition and action, or -1."""
    cond, act = P[0], P[1]
    n = P[9][META_MACRO]
    L = cond_row.shape[0]
    for i in range(n):
        if act[i] != action:
            continue
        same = True
        for j in range(L):
            if cond[i, j] != cond_row[j]:
                same = False
                break
        if same:
            return i
    return -1


@njit(cache=True)
def insert_in_population(P, cond_row, action, p, e, f, a_s, timestamp) -> int:
    """Butz & Wilson's INSERT IN POPULATION: merge into an identical macro-classifier
    (numerosity + 1) or append a new one. Returns the row."""
    i = find_identical(P, cond_row, action)
    if i >= 0:
        P[8][i] += 1
        P[9][META_MICRO] += 1
        return i
    return append(P, cond_row, action, p, e, f, a_s, 0, timestamp, 1)
