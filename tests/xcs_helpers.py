"""Small builders shared by the XCS core tests: populations written as text."""

from __future__ import annotations

import numpy as np

from sgxcs.population import Population
from sgxcs.xcs import parse_condition


def population(rows, n_inputs=3, n_actions=2, capacity=32) -> Population:
    """A population from ``rows``: dicts of ``Population.add`` keywords, condition as text."""
    p = Population(n_inputs, n_actions, capacity)
    for r in rows:
        r = dict(r)
        p.add(parse_condition(r.pop("condition", "#" * n_inputs), n_inputs), **r)
    return p


def cl(**kw) -> dict:
    """One classifier's ``Population.add`` keywords, with defaults for the unnamed ones."""
    base = dict(
        action=0,
        prediction=0.0,
        error=0.0,
        fitness=0.01,
        aset=1.0,
        experience=0,
        timestamp=0,
        numerosity=1,
    )
    base.update(kw)
    return base


def idx(*rows) -> np.ndarray:
    """Row numbers as the int64 index array the compiled routines take."""
    return np.array(rows, dtype=np.int64)


def bits(text: str) -> np.ndarray:
    """'0110' -> an int8 bit vector."""
    return np.array([int(c) for c in text], dtype=np.int8)
