"""Statistics of a reproduction: problems to convergence over runs, pairwise Mann-Whitney U tests
with the Vargha-Delaney A12 effect size, and the smoothed median / min-max curves of Figures 3-5.

Conventions (also stated in every report), each defined here once and used by every table (a
sweep's, a reproduction's, the guidance map's, ``sgxcs bench --learning``'s):

- A run that never converged has a convergence value of ``None``, "never". For the tests (and
  Figure 2's boxes) it counts as converging at ``problems + 1``: later than any run that
  converged, tied with every other run that never did (``horizon_values``).
- The median with "never" (``median_never``, and ``quantile``): an order statistic over *all*
  runs, a run that never converged ranking after every run that did; it is "never" (``None``:
  beyond the horizon) where it falls on such a run: for an odd count when more than half never
  converged, for an even count (the mean of the two middle values) when half or more did not.
  The same holds for any figure of a run that never reaches it (signals until convergence).
  ``min`` is never when none converged, ``max`` as soon as one did not.
- Tests (``reference_tests``): each model or cell against its reference, two-sided Mann-Whitney
  U on the horizon values, Holm-corrected over the family of tests. A page may add its own
  table of every pair (``pairwise_tests``, uncorrected: the paper's Figure 2 marks), labelled
  as such.
- ``A12(a, b) = P(X_a > X_b) + 0.5 P(X_a = X_b)`` over all pairs of runs: the probability that a
  run of ``a`` needs *more* problems than a run of ``b``. Below 0.5, ``a`` converges faster.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: Vargha & Delaney (2000): |A12 - 0.5| thresholds of a small, medium and large effect.
A12_THRESHOLDS = ((0.21, "large"), (0.14, "medium"), (0.06, "small"))


def horizon_values(values: Sequence[int | None], problems: int) -> list[int]:
    """Convergence values with every run that never converged counted as ``problems + 1``."""
    return [problems + 1 if v is None else int(v) for v in values]


def median_never(values: Sequence[int | float | None]) -> int | float | None:
    """The median of per-run figures where ``None`` is "never" (the run never got there),
    ranking after every number: ``None`` where the median falls on a never (see the module
    doc), or with no values. The middle value as given for an odd count, else the mean of the
    two middle values (an int where both are ints and their mean is whole)."""
    xs = sorted(values, key=lambda v: (v is None, 0.0 if v is None else v))
    n = len(xs)
    if n == 0:
        return None
    if n % 2:
        return xs[n // 2]
    a, b = xs[n // 2 - 1], xs[n // 2]
    if a is None or b is None:
        return None
    m = (a + b) / 2
    return int(m) if isinstance(a, int) and isinstance(b, int) and m.is_integer() else m


def convergence_stats(values: Sequence[int | None]) -> dict[str, Any]:
    """Runs, converged runs, median, min and max of problems to convergence (see the module
    doc for runs that never converged)."""
    def whole(x: int | float | None) -> int | float | None:
        return int(x) if x is not None and float(x).is_integer() else x

    known = [v for v in values if v is not None]
    n = len(values)
    return {
        "runs": n,
        "converged": len(known),
        "median": whole(median_never(values)),
        "min": whole(min(known)) if known else None,
        "max": whole(max(known)) if len(known) == n and n else None,
    }


def a12(x: Sequence[float], y: Sequence[float]) -> float:
    """Vargha-Delaney A12: P(X > Y) + 0.5 P(X = Y) over all pairs (x_i, y_j)."""
    xa = np.asarray(x, dtype=float)[:, None]
    ya = np.asarray(y, dtype=float)[None, :]
    if xa.size == 0 or ya.size == 0:
        raise ValueError("A12 needs at least one value on each side")
    return float(((xa > ya).sum() + 0.5 * (xa == ya).sum()) / (xa.size * ya.size))


def a12_magnitude(a: float) -> str:
    """``negligible``, ``small``, ``medium`` or ``large`` (Vargha & Delaney's thresholds)."""
    d = abs(a - 0.5)
    for threshold, name in A12_THRESHOLDS:
        if d >= threshold:
            return name
    return "negligible"


def significance_mark(p: float | None) -> str:
    """Figure 2's marks: ``***`` p < 0.001, ``**`` p < 0.01, ``*`` p < 0.05, else ``n.s.``."""
    if p is None or not math.isfinite(p):
        return "n.s."
    if p < 0.001:
        return "***"
    if p < 0.01:
        return "**"
    if p < 0.05:
        return "*"
    return "n.s."


def mann_whitney(x: Sequence[float], y: Sequence[float]) -> dict[str, Any]:
    """Two-sided Mann-Whitney U test of ``x`` against ``y`` (``scipy.stats.mannwhitneyu``,
    method ``auto``: exact for small samples without ties, else the normal approximation with
    tie and continuity corrections). ``U`` is the statistic of ``x``."""
    from scipy.stats import mannwhitneyu

    result = mannwhitneyu(x, y, alternative="two-sided", method="auto")
    p = float(result.pvalue)
    return {"U": float(result.statistic), "p": p if math.isfinite(p) else None}


def pairwise_tests(
    convergence: dict[str, Sequence[int | None]], problems: int
) -> list[dict[str, Any]]:
    """A page's addition to ``reference_tests``: every pair of models (in the given order), U,
    p (uncorrected), A12 and Figure 2's mark of that p, on the convergence values with runs
    that never converged counted as ``problems + 1`` (the paper's Figure 2 marks)."""
    keys = [k for k, v in convergence.items() if len(v) > 0]
    tests = []
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            x = horizon_values(convergence[a], problems)
            y = horizon_values(convergence[b], problems)
            mw = mann_whitney(x, y)
            effect = a12(x, y)
            tests.append(
                {
                    "a": a,
                    "b": b,
                    "n_a": len(x),
                    "n_b": len(y),
                    "U": mw["U"],
                    "p": mw["p"],
                    "mark": significance_mark(mw["p"]),
                    "a12": effect,
                    "a12_magnitude": a12_magnitude(effect),
                }
            )
    return tests


def reference_tests(
    horizons: Mapping[str, Sequence[int]], reference: Mapping[str, str]
) -> dict[str, dict[str, Any]]:
    """The one rule of tests: each key against its reference (``reference[key]``; a key that is
    its own reference, or whose side has no runs, is not tested), two-sided Mann-Whitney U on
    the horizon values (``horizon_values``) with A12, then Holm's correction over the family of
    tests and Figure 2's mark of the corrected p. Every key gets ``p_holm`` and ``mark`` (None
    where untested); a tested one ``U``, ``p``, ``a12`` and ``a12_magnitude`` too."""
    out: dict[str, dict[str, Any]] = {}
    for key, x in horizons.items():
        ref = reference[key]
        y = horizons.get(ref, [])
        out[key] = {}
        if key != ref and len(x) and len(y):
            mw = mann_whitney(x, y)
            effect = a12(x, y)
            out[key] = {"U": mw["U"], "p": mw["p"], "a12": effect,
                        "a12_magnitude": a12_magnitude(effect)}  # fmt: skip
    adjusted = holm([t.get("p") for t in out.values()])
    for t, p in zip(out.values(), adjusted):
        t["p_holm"] = p
        t["mark"] = significance_mark(p) if p is not None else None
    return out


def moving_average(x: Sequence[float], window: int) -> np.ndarray:
    """Trailing moving average: point ``i`` is the mean of the last ``window`` values up to and
    including ``i`` (of all ``i + 1`` values while fewer than ``window`` exist)."""
    if window < 1:
        raise ValueError(f"window={window}: expected a positive number")
    a = np.asarray(x, dtype=float)
    c = np.concatenate(([0.0], np.cumsum(a)))
    i = np.arange(1, a.size + 1)
    lo = np.maximum(i - window, 0)
    return (c[i] - c[lo]) / (i - lo)


def band(curves: Sequence[Sequence[float]]) -> dict[str, np.ndarray]:
    """Median, min and max over runs (rows) at each point (column)."""
    m = np.asarray(curves, dtype=float)
    if m.ndim != 2 or m.shape[0] == 0:
        raise ValueError(f"expected one curve per run (a 2-d array); got shape {m.shape}")
    return {"median": np.median(m, axis=0), "min": m.min(axis=0), "max": m.max(axis=0)}


def quantile(values: Sequence[int | float | None], q: float) -> int | float | None:
    """The ``q`` quantile of convergence values (numpy's default: linear between the two nearest
    order statistics), a run that never converged (None) ranking after every run that did; None
    where the quantile depends on such a run (it lies beyond the horizon), or with no values."""
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"q={q}: expected a quantile in [0, 1]")
    ranked = sorted(math.inf if v is None else float(v) for v in values)
    if not ranked:
        return None
    pos = q * (len(ranked) - 1)
    lo, frac = int(math.floor(pos)), pos - math.floor(pos)
    hi = min(lo + 1, len(ranked) - 1)
    a, b = ranked[lo], ranked[hi]
    if not math.isfinite(a) or (frac > 0 and not math.isfinite(b)):
        return None
    x = a + frac * (b - a) if frac > 0 else a
    return int(x) if float(x).is_integer() else x


def holm(pvalues: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down correction of ``pvalues`` for multiple tests (None: no test, left out
    of the family and returned as None). Adjusted p: ``max_{j<=i} min(1, (m - j + 1) p_(j))``."""
    known = sorted((p, i) for i, p in enumerate(pvalues) if p is not None)
    m = len(known)
    out: list[float | None] = [None] * len(pvalues)
    running = 0.0
    for rank, (p, i) in enumerate(known):
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out
