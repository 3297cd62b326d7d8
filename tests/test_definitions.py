"""One definition of each idea (issue 22): the streak, convergence, "final", the median with
"never", the tests against a reference, ``[run]``'s typed owner, and a Run that carries its
config and seed. Each test pins the one definition and checks every user takes it."""

from __future__ import annotations

import dataclasses
import importlib.util
import random
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.analysis import stats, tables
from experiments.bench import learning
from experiments.run import build as build_module
from experiments.run import config as cfg
from experiments.run import execute as execute_module
from experiments.run import loop as loop_module
from experiments.run.build import Run, build
from experiments.run.execute import execute
from experiments.run.loop import iterate
from experiments.run.metrics import (
    BENCHMARK_WINDOW,
    convergence_problem,
    explore_problems_to_streak,
    final,
    final_of,
    first_streak,
    headline,
)
from experiments.run.settings import RUN_DEFAULTS, RunSettings
from experiments.run.trials import Trial, read_trials

ROOT = Path(__file__).resolve().parents[1]


def _trials(outcomes: list[int], steps: list[int] | None = None) -> list[Trial]:
    """Alternating explore/exploit Trials, exploit j optimal as ``outcomes[j]``."""
    rows = []
    for j, ok in enumerate(outcomes):
        s = steps[j] if steps else 1 + (1 - ok)
        rows.append(Trial(2 * j, "explore", 3, 0.0, 0, 5, 9, j))
        rows.append(Trial(2 * j + 1, "exploit", s, 1000.0 * ok, ok, 5 + j, 9 + j, j))
    return rows


# -- the streak and convergence -----------------------------------------------------------------


def _old_convergence(trials, window):  # the definition before issue 22, as a reference
    run = 0
    for t in trials:
        if t["mode"] == "exploit":
            run = run + 1 if int(t["optimal"]) else 0
            if run >= window:
                return int(t["problem"]) + 1
    return None


def test_the_one_streak_gives_convergence_and_the_benchmarks_1000_in_a_row():
    rng = random.Random(5)
    for _ in range(200):
        outcomes = [int(rng.random() < 0.8) for _ in range(rng.randrange(1, 60))]
        trials = _trials(outcomes)
        window = rng.randrange(1, 6)
        done = first_streak(outcomes, window)
        assert convergence_problem(trials, window) == _old_convergence(trials, window)
        assert explore_problems_to_streak(trials, window) == done
        assert learning.streak(outcomes, window) == done  # the bench's is the same streak
        if done is not None:  # exploit j (1-based) is problem 2j: convergence = 2 x explores
            assert convergence_problem(trials, window) == 2 * done
    assert first_streak([1, 1, 0, 1, 1, 1], 3) == 6 and first_streak([1, 0], 2) is None


def test_xcs_diagnosis_and_the_bench_count_the_1000_streak_alike():
    spec = importlib.util.spec_from_file_location("xcs_diagnosis", ROOT / "benchmarks" /
                                                  "xcs_diagnosis.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("xcs_diagnosis", module)
    spec.loader.exec_module(module)
    outcomes = [0] * 7 + [1] * BENCHMARK_WINDOW + [0]
    assert module.streak(outcomes) == learning.streak(outcomes) == 7 + BENCHMARK_WINDOW
    assert module.median is stats.median_never
    assert learning.WINDOW == BENCHMARK_WINDOW


# -- "final" ------------------------------------------------------------------------------------


def test_final_is_the_mean_over_the_last_window_test_problems():
    steps = [5, 4, 3, 2, 1, 1, 1]
    trials = _trials([0, 0, 0, 1, 1, 1, 1], steps)
    assert final(trials, "steps", 3) == 1.0
    assert final(trials, "steps", 5) == pytest.approx(np.mean([3, 2, 1, 1, 1]))
    assert final(trials, "steps", 100) == pytest.approx(np.mean(steps))
    assert final_of(steps, 3) == final(trials, "steps", 3)
    assert final([], "steps", 3) is None and final_of([], 3) is None
    h = headline("convergence", trials, 4, None)
    assert h["final_steps"] == final(trials, "steps", 4) and h["window"] == 4
    assert "mean_steps_last_1000_exploit" not in h  # the study's headline has one "final"


def test_a_sweep_row_and_a_reproduction_take_the_one_final(tmp_path):
    config = cfg.load("buttons_xcs", ["run.problems=400", "run.window=50"])
    summary = execute(config, 0, tmp_path, progress=False)
    trials = read_trials(tmp_path / "trials.csv")
    assert summary["headline"]["final_steps"] == final(trials, "steps", 50)
    from experiments.paper.results import curve_figures, load_run

    data = load_run(tmp_path, "buttons_xcs", 0, 50)
    curves = curve_figures([data], 50)
    assert curves["steps_final"] == final(trials, "steps", 50)
    assert curves["reward_final"] == final(trials, "reward", 50)


# -- the median with "never" -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("values", "median"),
    [
        ([], None),
        ([7], 7),
        ([None], None),
        ([3, 1, 2], 2),
        ([3, None, 1], 3),  # one never of three: the middle value is a run that converged
        ([None, 1, None], None),  # more than half never converged
        ([1, 2, 3, 4], 2.5),
        ([1, 3, 5, None], 4),  # an int where both middle values are ints and it is whole
        ([1, 2, None, None], None),  # half never converged (even count): never
        ([1.5, 2.5], 2.0),
    ],
)
def test_the_median_with_never(values, median):
    got = stats.median_never(values)
    assert got == median and type(got) is type(median)
    assert stats.convergence_stats(values)["median"] == (
        None if median is None else (int(median) if float(median).is_integer() else median)
    )
    assert learning.median is stats.median_never
    # the quartile function agrees with the median at q = 0.5
    if values:
        assert stats.quantile(values, 0.5) == median


def test_a_sweeps_signal_median_ranks_a_run_that_never_converged_last():
    cell = _Cell("c")
    runs = [
        {"cell": "c", "status": "ok", "converged": True, "problems_to_convergence": 100,
         "signals_to_convergence": 40, "signals_total": 90, "final_steps": 2.0,
         "final_reward": 1.0, "final_macro": 9, "wall_s": 1.0},
        {"cell": "c", "status": "ok", "converged": False, "problems_to_convergence": None,
         "signals_to_convergence": None, "signals_total": 300, "final_steps": 3.0,
         "final_reward": 0.5, "final_macro": 10, "wall_s": 1.0},
    ]  # fmt: skip
    (row,) = tables.cell_rows([cell], runs, "c")
    assert row["median"] is None  # half never converged
    assert row["signals_to_convergence_median"] is None  # not 40: the never is not dropped
    (row,) = tables.cell_rows([cell], runs + [dict(runs[0])], "c")
    assert row["median"] == 100 and row["signals_to_convergence_median"] == 40


# -- tests: against the reference, Holm-corrected -----------------------------------------------


@dataclasses.dataclass
class _Cell:
    key: str
    label: str = ""
    values: dict = dataclasses.field(default_factory=dict)
    config: dict = dataclasses.field(default_factory=lambda: {"run": {"problems": 1000}})


def test_the_one_rule_of_tests_is_against_the_reference_with_holm():
    horizons = {"ref": [100, 120, 130, 140], "a": [300, 320, 330, 340], "b": [110, 125, 135, 150],
                "c": []}  # fmt: skip
    tests = stats.reference_tests(horizons, dict.fromkeys(horizons, "ref"))
    assert tests["ref"] == {"p_holm": None, "mark": None}
    assert tests["c"] == {"p_holm": None, "mark": None}  # no runs: not tested
    raw = [stats.mann_whitney(horizons[k], horizons["ref"])["p"] for k in ("a", "b")]
    assert [tests[k]["p"] for k in ("a", "b")] == raw
    assert [tests[k]["p_holm"] for k in ("a", "b")] == stats.holm(raw)
    assert tests["a"]["a12"] == 1.0 and tests["a"]["mark"] == stats.significance_mark(
        tests["a"]["p_holm"]
    )
    # a sweep's cells take it as it is
    cells = [_Cell(k) for k in ("ref", "a", "b")]
    runs = [
        {"cell": k, "status": "ok", "converged": True, "problems_to_convergence": v,
         "signals_to_convergence": 0, "signals_total": 0, "final_steps": 1.0,
         "final_reward": 1.0, "final_macro": 1, "wall_s": 1.0}
        for k in ("ref", "a", "b") for v in horizons[k]
    ]  # fmt: skip
    rows = {r["cell"]: r for r in tables.cell_rows(cells, runs, "ref")}
    for k in ("ref", "a", "b"):
        for field in ("p", "p_holm", "a12", "mark"):
            assert rows[k].get(field) == tests[k].get(field)


def test_the_paper_page_adds_its_pairwise_table_beside_the_reference_tests():
    from experiments.paper.results import summarize

    manifest = {"problems": 1000, "seeds": [0, 1, 2],
                "models": [{"key": k, "label": k.upper(), "spec": k,
                            "config": {"run": {"name": k}}}
                           for k in ("xcs", "sg", "rb")]}  # fmt: skip
    values = {"xcs": [100, 120, 130], "sg": [300, None, 330], "rb": [110, 125, 135]}
    runs = {k: [_RunData(k, s, c) for s, c in enumerate(v)] for k, v in values.items()}
    summary = summarize(manifest, runs, 500, 500)
    ref = summary["tests_vs_reference"]
    assert {t["reference"] for t in ref.values()} == {"xcs"}
    horizons = {k: stats.horizon_values(v, 1000) for k, v in values.items()}
    assert ref == {k: {"reference": "xcs", **t} for k, t in stats.reference_tests(
        horizons, dict.fromkeys(values, "xcs")).items()}  # fmt: skip
    assert [(t["a"], t["b"]) for t in summary["tests"]] == [("xcs", "sg"), ("xcs", "rb"),
                                                             ("sg", "rb")]  # fmt: skip


@dataclasses.dataclass
class _RunData:
    key: str
    seed: int
    convergence: int | None
    steps: np.ndarray = dataclasses.field(default_factory=lambda: np.array([2.0, 1.0]))
    reward: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, 1.0]))
    macro: np.ndarray = dataclasses.field(default_factory=lambda: np.array([5.0, 6.0]))
    signals: np.ndarray = dataclasses.field(default_factory=lambda: np.array([1.0, 2.0]))


# -- [run]'s typed owner ---------------------------------------------------------------------------


def test_run_settings_is_frozen_and_fills_the_same_defaults():
    s = RunSettings.from_dict({"env": "sgxcs/Multiplexer-v0", "problems": 10})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.problems = 11  # type: ignore[misc]
    assert list(RUN_DEFAULTS) == ["headline", "window", "exploit_learning", "exploration",
                                  "epsilon", "p_explore"]  # fmt: skip
    assert {k: getattr(s, k) for k in RUN_DEFAULTS} == RUN_DEFAULTS
    assert RunSettings.from_dict({"env": "e", "problems": 1, "exploit_learning": True})\
        .exploit_learning == "full"  # fmt: skip
    for name in ("mux6", "maze4", "buttons_sgxcs", "buttons_dqn"):
        config = cfg.load(name)
        assert cfg.settings(config) == RunSettings(**config["run"])


@pytest.mark.parametrize(
    ("run", "message"),
    [
        ({"problems": 10}, "config has no run.env"),
        ({"env": "e"}, "config has no run.problems"),
        ({"env": "e", "problems": 10, "speed": 1}, "unknown key run.speed; expected some of"),
        ({"env": "e", "problems": "10"}, "run.problems='10': expected int"),
        ({"env": "e", "problems": True}, "run.problems=True: expected int"),
        ({"env": "e", "problems": 0}, "run.problems=0: expected a positive number"),
        ({"env": "e", "problems": 5, "window": 0}, "run.window=0: expected a positive number"),
        ({"env": "e", "problems": 5, "epsilon": 1.5}, "run.epsilon=1.5: expected a probability"),
        ({"env": "e", "problems": 5, "p_explore": "x"}, "run.p_explore='x': expected float or int"),
        ({"env": "e", "problems": 5, "exploit_learning": "some"},
         "run.exploit_learning='some': expected one of ['none', 'update', 'full']"),
        ({"env": "e", "problems": 5, "exploration": "x"}, "run.exploration='x': expected one of"),
        ({"env": "e", "problems": 5, "name": "a/b"}, "run.name='a/b': expected a plain folder"),
        ({"env": "e", "problems": 5, "headline": "x"}, "run.headline='x': expected one of"),
    ],
)
def test_run_settings_refuse_as_the_config_check_did(run, message):
    with pytest.raises(ValueError, match=f"^{_escape(message)}"):
        RunSettings.from_dict(run)
    with pytest.raises(ValueError, match=f"^{_escape(message)}"):
        cfg.resolve({"run": run})


def _escape(text: str) -> str:
    import re

    return re.escape(text)


# -- a Run carries its config and seed ----------------------------------------------------------


def test_a_run_carries_its_config_seed_and_settings_and_is_built_once(tmp_path, monkeypatch):
    config = cfg.load("mux6", ["run.problems=20"])
    run = build(config, 3)
    assert isinstance(run, Run) and run.config is config and run.seed == 3
    assert run.settings == cfg.settings(config)
    first = [t.row() for t in iterate(run)]
    assert len(first) == 20 and [t.row() for t in iterate(build(config, 3))] == first
    builds = []
    real = build_module.build

    def counting(c, s):
        builds.append(s)
        return real(c, s)

    monkeypatch.setattr(execute_module, "build", counting)
    assert not hasattr(loop_module, "build")  # the loop cannot build a second run
    summary = execute(config, 3, tmp_path, progress=False)
    assert builds == [3]
    assert summary["config"] == config and summary["seed"] == 3
    assert [list(r.values()) for r in read_trials(tmp_path / "trials.csv")] == first
