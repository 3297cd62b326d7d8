"""Statistics of the reproduction: A12, Mann-Whitney U, convergence summaries, smoothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.analysis import stats


def test_a12_by_hand():
    # x = [1, 2, 3], y = [2, 4]: pairs (x > y): (3,2) -> 1; ties: (2,2) -> 1; of 6 pairs
    assert stats.a12([1, 2, 3], [2, 4]) == pytest.approx((1 + 0.5 * 1) / 6)
    assert stats.a12([2, 4], [1, 2, 3]) == pytest.approx((4 + 0.5 * 1) / 6)
    assert stats.a12([5, 6], [1, 2]) == 1.0
    assert stats.a12([1, 2], [5, 6]) == 0.0
    assert stats.a12([7, 7], [7]) == 0.5


def test_a12_is_u_over_n1_n2():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 10, 9)
    y = rng.integers(0, 10, 7)
    u = stats.mann_whitney(x, y)["U"]
    assert stats.a12(x, y) == pytest.approx(u / (len(x) * len(y)))


def test_a12_refuses_empty():
    with pytest.raises(ValueError):
        stats.a12([], [1])


def test_a12_magnitudes():
    assert stats.a12_magnitude(0.5) == "negligible"
    assert stats.a12_magnitude(0.6) == "small"
    assert stats.a12_magnitude(0.3) == "medium"
    assert stats.a12_magnitude(0.0) == "large"


def test_mann_whitney_exact_small_sample():
    # all of x below all of y, 3 vs 3, no ties: exact two-sided p = 2 / C(6, 3) = 0.1
    r = stats.mann_whitney([1, 2, 3], [4, 5, 6])
    assert r["U"] == 0.0
    assert r["p"] == pytest.approx(0.1)


def test_significance_marks():
    assert stats.significance_mark(0.0009) == "***"
    assert stats.significance_mark(0.009) == "**"
    assert stats.significance_mark(0.049) == "*"
    assert stats.significance_mark(0.05) == "n.s."
    assert stats.significance_mark(None) == "n.s."
    assert stats.significance_mark(math.nan) == "n.s."


def test_convergence_stats_with_runs_that_never_converged():
    s = stats.convergence_stats([300, None, 100, 200])
    assert s == {"runs": 4, "converged": 3, "median": 250, "min": 100, "max": None}
    # half the runs never converged: the median falls beyond the horizon
    s = stats.convergence_stats([None, 100, None, 200])
    assert s["median"] is None and s["min"] == 100 and s["max"] is None
    assert stats.convergence_stats([None, None])["min"] is None
    assert stats.convergence_stats([101, 200, 300])["median"] == 200
    assert stats.convergence_stats([100, 201])["median"] == 150.5
    assert stats.convergence_stats([]) == {
        "runs": 0, "converged": 0, "median": None, "min": None, "max": None,
    }  # fmt: skip


def test_never_converged_counts_as_problems_plus_one():
    assert stats.horizon_values([5, None], 1000) == [5, 1001]
    tests = stats.pairwise_tests({"a": [10, 20, 30], "b": [None, None, None]}, 100)
    (t,) = tests
    assert (t["a"], t["b"], t["n_a"], t["n_b"]) == ("a", "b", 3, 3)
    assert t["a12"] == 0.0  # a always converges first
    assert t["p"] == pytest.approx(stats.mann_whitney([10, 20, 30], [101, 101, 101])["p"])
    # two models that never converged are tied everywhere
    (t,) = stats.pairwise_tests({"a": [None] * 4, "b": [None] * 4}, 100)
    assert t["a12"] == 0.5 and t["mark"] == "n.s."


def test_pairwise_tests_cover_every_pair_in_order():
    tests = stats.pairwise_tests({"x": [1, 2], "y": [3, 4], "z": [5, 6], "empty": []}, 10)
    assert [(t["a"], t["b"]) for t in tests] == [("x", "y"), ("x", "z"), ("y", "z")]


def test_moving_average_is_trailing_with_an_expanding_start():
    out = stats.moving_average([2, 4, 6, 8, 10], 3)
    assert out.tolist() == pytest.approx([2, 3, 4, 6, 8])
    assert stats.moving_average([1, 2], 10).tolist() == pytest.approx([1, 1.5])
    with pytest.raises(ValueError):
        stats.moving_average([1], 0)


def test_band_over_runs():
    b = stats.band([[1, 5], [3, 1], [2, 9]])
    assert b["median"].tolist() == [2, 5]
    assert b["min"].tolist() == [1, 1]
    assert b["max"].tolist() == [3, 9]
    with pytest.raises(ValueError):
        stats.band([])
