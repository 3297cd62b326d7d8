"""Headline figures computed from a run's trials (the rows of ``trials.csv``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def exploit_rows(trials: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [t for t in trials if t["mode"] == "exploit"]


def convergence_problem(trials: Sequence[dict[str, Any]], window: int = 500) -> int | None:
    """The first problem number (1-based, counting every problem) at which the last ``window``
    exploit problems were all optimal; None when that never happened."""
    run = 0
    for t in trials:
        if t["mode"] != "exploit":
            continue
        run = run + 1 if int(t["optimal"]) else 0
        if run >= window:
            return int(t["problem"]) + 1
    return None


def explore_problems_to_streak(trials: Sequence[dict[str, Any]], window: int = 1000) -> int | None:
    """Explore problems done when the last ``window`` exploit problems were first all optimal
    (the multiplexer's "all correct" figure); None when never."""
    explore = 0
    run = 0
    for t in trials:
        if t["mode"] == "explore":
            explore += 1
            continue
        run = run + 1 if int(t["optimal"]) else 0
        if run >= window:
            return explore
    return None


def mean_last(trials: Sequence[dict[str, Any]], key: str, n: int = 1000) -> float | None:
    """Mean of ``key`` over the last ``n`` exploit problems."""
    rows = exploit_rows(trials)[-n:]
    return float(np.mean([float(t[key]) for t in rows])) if rows else None


def headline(kind: str, trials: Sequence[dict[str, Any]], window: int, N: int | None) -> dict:
    """The benchmark's headline figures."""
    last = trials[-1] if trials else {}
    out: dict[str, Any] = {
        "final_macro": int(last.get("macro", 0)),
        "final_micro": int(last.get("micro", 0)),
    }
    if kind == "mux":
        out["explore_problems_to_1000_correct"] = explore_problems_to_streak(trials, 1000)
        out["exploit_accuracy_last_1000"] = mean_last(trials, "optimal", 1000)
        if N:
            out["macro_fraction_of_N"] = out["final_macro"] / N
    elif kind == "maze":
        out["mean_steps_last_1000_exploit"] = mean_last(trials, "steps", 1000)
        out["optimal_fraction_last_1000_exploit"] = mean_last(trials, "optimal", 1000)
    else:
        out["window"] = window
        out["problems_to_convergence"] = convergence_problem(trials, window)
        out["mean_steps_last_1000_exploit"] = mean_last(trials, "steps", 1000)
    return out
