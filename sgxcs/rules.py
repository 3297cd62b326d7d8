"""Rules as text: a macro-classifier in the layout of Table 2 of the paper, conditions and
states as strings ('0', '1', '#') and back."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .population import DONT_CARE


@dataclass(frozen=True)
class Rule:
    """One macro-classifier as Table 2 of the paper lays it out."""

    condition: str
    action: int
    prediction: float
    error: float
    fitness: float
    experience: int
    numerosity: int


def _bits_string(x: np.ndarray) -> str:
    return "".join(str(int(v)) for v in x)


def parse_bits(text: Any, n_inputs: int) -> np.ndarray:
    """A saved state ('0110') as an int8 bit vector; refuses a wrong length or symbol."""
    if not isinstance(text, str) or len(text) != n_inputs or set(text) - set("01"):
        raise ValueError(f"state {text!r}: expected {n_inputs} bits '0'/'1'")
    return np.array([int(c) for c in text], dtype=np.int8)


def condition_string(row: np.ndarray) -> str:
    """A condition row as text: '0', '1' and '#'."""
    return "".join("#" if c == DONT_CARE else str(int(c)) for c in row)


def parse_condition(text: Any, n_inputs: int) -> np.ndarray:
    """The inverse of ``condition_string``; refuses a wrong length or symbol."""
    if not isinstance(text, str) or len(text) != n_inputs or set(text) - set("01#"):
        raise ValueError(f"condition {text!r}: expected {n_inputs} symbols of '0', '1', '#'")
    return np.array([DONT_CARE if c == "#" else int(c) for c in text], dtype=np.int8)


def format_rules(rules: list[Rule], limit: int | None = None) -> str:
    """Rules as a text table in the layout of Table 2 (Cond Act Pred Err Fit Exp Num)."""
    lines = ["Cond\tAct\tPred\tErr\tFit\tExp\tNum"]
    for r in rules[:limit]:
        lines.append(
            f"{r.condition}\t{r.action}\t{r.prediction:.0f}\t{r.error:.0f}\t{r.fitness:.2f}\t"
            f"{r.experience}\t{r.numerosity}"
        )
    return "\n".join(lines) + "\n"
