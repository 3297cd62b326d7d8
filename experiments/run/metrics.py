"""A run's figures from its trials (the rows of ``trials.csv``, or the run's own ``Trial``s): the
one streak, the one convergence criterion and the one "final", each defined here once.

- The streak: the test problems done when the last ``window`` of them were first all optimal
  (``first_streak``). Convergence (``convergence_problem``) is the problem, counting every
  problem, at which that happens; the multiplexer benchmark's "explore problems until 1000
  exploit problems in a row correct" is the same streak counted in learning problems.
- "Final" (``final``): a run's final value of a per-problem figure (steps, reward, optimal) is
  its mean over the last ``run.window`` test problems: the span the convergence criterion
  judges, the run's own setting (recorded in its config), so a run that converged at its end
  has its final figures taken over the very problems that met the criterion. A smoothing
  window of a figure's curves is a drawing choice, not a run's figure; the benchmarks'
  "last 1000" are the literature's fixed span (``BENCHMARK_WINDOW``), named by their count.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

#: The benchmarks' span (Butz & Wilson 2001, xcsf): "1000 exploit problems in a row correct" and
#: the figures of the last 1000 exploit problems, named by this count in the mux and maze
#: headlines and in ``sgxcs bench --learning``.
BENCHMARK_WINDOW = 1000


def exploit_rows(trials: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [t for t in trials if t["mode"] == "exploit"]


def first_streak(outcomes: Iterable[float], window: int) -> int | None:
    """How many test problems were done when the last ``window`` of them were first all
    optimal (``outcomes``: each test problem's 0/1, in order); None when that never happened.
    The one streak: convergence and the benchmark's "1000 in a row" are both counted from it."""
    run = 0
    for j, ok in enumerate(outcomes):
        run = run + 1 if ok else 0
        if run >= window:
            return j + 1
    return None


def _streak_row(trials: Sequence[dict[str, Any]], window: int) -> tuple[int, int] | None:
    """(test problems done, the 0-based problem number of the last one) at the first streak."""
    test = exploit_rows(trials)
    done = first_streak((int(t["optimal"]) for t in test), window)
    return None if done is None else (done, int(test[done - 1]["problem"]))


def convergence_problem(trials: Sequence[dict[str, Any]], window: int = 500) -> int | None:
    """The first problem number (1-based, counting every problem) at which the last ``window``
    exploit problems were all optimal; None when that never happened."""
    at = _streak_row(trials, window)
    return None if at is None else at[1] + 1


def explore_problems_to_streak(trials: Sequence[dict[str, Any]], window: int = 1000) -> int | None:
    """Explore problems done when the last ``window`` exploit problems were first all optimal
    (the multiplexer's "all correct" figure); None when never."""
    at = _streak_row(trials, window)
    return None if at is None else at[1] + 1 - at[0]  # the problems before, less the tests


def final(trials: Sequence[dict[str, Any]], key: str, window: int) -> float | None:
    """A run's final ``key``: its mean over the last ``window`` test problems (``run.window``;
    see the module doc); None without test problems."""
    return final_of([float(t[key]) for t in exploit_rows(trials)], window)


def final_of(values: Sequence[float], window: int) -> float | None:
    """``final`` of one figure's per-test-problem values, in order (a page's column of them)."""
    last = np.asarray(values, dtype=float)[-window:]
    return float(np.mean(last)) if last.size else None


def headline(kind: str, trials: Sequence[dict[str, Any]], window: int, N: int | None) -> dict:
    """The run's headline figures: the benchmark's (``mux``, ``maze``: over the last
    ``BENCHMARK_WINDOW`` exploit problems) or the study's (``convergence``: with ``window``)."""
    last = trials[-1] if trials else {}
    out: dict[str, Any] = {
        "final_macro": int(last.get("macro", 0)),
        "final_micro": int(last.get("micro", 0)),
    }
    n = BENCHMARK_WINDOW
    if kind == "mux":
        out["explore_problems_to_1000_correct"] = explore_problems_to_streak(trials, n)
        out["exploit_accuracy_last_1000"] = final(trials, "optimal", n)
        if N:
            out["macro_fraction_of_N"] = out["final_macro"] / N
    elif kind == "maze":
        out["mean_steps_last_1000_exploit"] = final(trials, "steps", n)
        out["optimal_fraction_last_1000_exploit"] = final(trials, "optimal", n)
    else:
        out["window"] = window
        out["problems_to_convergence"] = convergence_problem(trials, window)
        out["final_steps"] = final(trials, "steps", window)
    return out
