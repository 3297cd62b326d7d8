"""The metrics of teaching (experiments/run/teaching.py): the greedy policy's share of optimal
states and the meaning recovered, on models that answer by hand; the summary of a guided run
(and none for an unguided one); the probes change no trial; [run] teaching_every checked."""

from __future__ import annotations

import hashlib
import json
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the sgxcs/ envs)
from envs.teacher import build_teacher
from envs.values import solve
from experiments.cli import main
from experiments.run import config as cfg
from experiments.run.execute import execute
from experiments.run.teaching import THRESHOLDS, TeachingMetrics, _recovery
from sgxcs.protocols import Prediction


class Table:
    """A model answering ``predict`` from a table: state bits (as bytes) -> per-action values."""

    def __init__(self, values: dict[bytes, np.ndarray]) -> None:
        self.values = values

    def predict(self, x: np.ndarray) -> Prediction:
        v = np.asarray(self.values[np.asarray(x).tobytes()], dtype=float)
        return Prediction(v, v, np.ones(v.shape, dtype=bool))


def _run(mode: str = "reward", **teacher_options):
    """A run of the button task whose Task Model is Q* and whose Social Model knows the true
    value of every correct signal (``mode``: reward or qvalue), both as tables."""
    env = gym.make("sgxcs/ButtonPress-v0")
    env.reset(seed=0)
    teacher, encode_signal = build_teacher("paper", env, teacher_options, 3, None)
    encode_state = env.unwrapped.state_encoder()
    values = solve(env, 0.7)
    obs = values.transitions.observations
    task = Table({encode_state(o).tobytes(): values.q[k] for k, o in enumerate(obs)})
    truth_of = values.q if mode == "qvalue" else values.reward
    by_signal: dict = {}
    for k, o in enumerate(obs):
        by_signal.setdefault(teacher.correct_signal(o), []).append(k)
    social = Table({encode_signal(s).tobytes(): truth_of[ks].mean(axis=0)
                    for s, ks in by_signal.items()})  # fmt: skip
    agent = SimpleNamespace(task_model=task, social_model=social,
                            config=SimpleNamespace(social_mode=mode))  # fmt: skip
    run = SimpleNamespace(env=env, agent=agent, teacher=teacher, encode_state=encode_state,
                          encode_signal=encode_signal,
                          settings=SimpleNamespace(problems=1000, teaching_every=10))  # fmt: skip
    return run, task, social, values, obs


@pytest.mark.parametrize("mode", ["reward", "qvalue"])
def test_a_model_that_knows_everything_scores_everything(mode):
    run, *_ = _run(mode)
    tm = TeachingMetrics(run, 10)
    tm.probe(9, 40)
    assert tm.probes == [(9, 40, 1.0, True)]


def test_the_share_counts_the_states_with_an_optimal_greedy_action():
    run, task, _, values, obs = _run()
    tm = TeachingMetrics(run, 10)
    tm.probe(0, 0)
    broken = 0
    for k, o in enumerate(obs[:7]):  # make press the greedy action in 7 states
        key = run.encode_state(o).tobytes()
        v = task.values[key].copy()
        v[0] = v.max() + 1
        task.values[key] = v
        broken += not values.optimal[k, 0]
    assert broken > 0
    assert tm.share_optimal() == pytest.approx(1 - broken / len(obs))


def test_a_social_model_with_nod_and_shake_swapped_ranks_them_wrong():
    run, _, social, _, _ = _run()
    tm = TeachingMetrics(run, 10)
    tm.probe(0, 0)
    for key, v in list(social.values.items()):
        social.values[key] = -v  # a press after a nod now predicts -1000
    assert tm.ranks_right(0) is False


def test_after_a_switch_the_right_ranking_is_the_swapped_one():
    run, _, social, _, _ = _run(switch_at=50)
    tm = TeachingMetrics(run, 10)
    tm.probe(0, 0)
    assert tm.ranks_right(49) is True and tm.ranks_right(50) is False
    for key, v in list(social.values.items()):
        social.values[key] = -v
    assert tm.ranks_right(49) is False and tm.ranks_right(50) is True


def test_qvalue_mode_also_wants_each_signals_best_action_on_top():
    run, _, social, _, _ = _run("qvalue")
    tm = TeachingMetrics(run, 10)
    tm.probe(0, 0)
    key = next(iter(social.values))
    v = social.values[key].copy()
    order = np.argsort(v)
    v[order[-1]], v[order[-2]] = v[order[-2]], v[order[-1]]  # the best action second
    social.values[key] = v
    assert tm.ranks_right(0) is False


def test_recovery_first_right_right_from_and_stays():
    assert _recovery([(9, False), (19, True), (29, True)]) == {
        "first_right": 19, "right_from": 19, "stays": True}  # fmt: skip
    assert _recovery([(9, True), (19, False), (29, True)]) == {
        "first_right": 9, "right_from": 29, "stays": False}  # fmt: skip
    assert _recovery([(9, True), (19, False)]) == {
        "first_right": 9, "right_from": None, "stays": False}  # fmt: skip


def test_the_thresholds_are_sabls():
    assert THRESHOLDS == (0.5, 0.75, 1.0)


def test_a_guided_run_has_teaching_metrics_and_its_trials_are_unchanged(tmp_path):
    digests, summaries = [], []
    for every in (0, 25):
        out = tmp_path / str(every)
        execute(cfg.load("buttons_sgxcs_terminal",
                         ["run.problems=300", f"run.teaching_every={every}"]), 2, out,
                progress=False)  # fmt: skip
        digests.append(hashlib.sha256((out / "trials.csv").read_bytes()).digest())
        summaries.append(json.loads((out / "summary.json").read_text()))
    assert digests[0] == digests[1]  # the probes only query the models
    assert "teaching" not in summaries[0]
    t = summaries[1]["teaching"]
    assert t["every"] == 25 and t["probes"] == 12 and t["states"] == 25
    assert set(t["to_optimal"]) == {"0.5", "0.75", "1.0"}
    reached = [v for v in t["to_optimal"].values() if v is not None]
    assert [r["signals"] for r in reached] == sorted(r["signals"] for r in reached)
    assert set(t["meaning"]) == {"first_right", "right_from", "stays"}


def test_an_unguided_run_has_none_and_the_default_config_has_no_new_key(tmp_path):
    config = cfg.load("buttons_xcs", ["run.problems=50"])
    assert "teaching_every" not in config["run"]
    summary = execute(config, 0, tmp_path / "x", progress=False)
    assert "teaching" not in summary


def test_a_switch_reports_its_recovery(tmp_path):
    summary = execute(cfg.load("buttons_sgxcs_terminal",
                               ["run.problems=200", "teacher.switch_at=100",
                                "run.teaching_every=20"]), 0, None)  # fmt: skip
    switch = summary["teaching"]["switch"]
    assert switch["at"] == 100 and set(switch) == {"at", "meaning", "policy_optimal_from"}


@pytest.mark.parametrize("value", ["-1", "1.5", "true"])
def test_a_bad_teaching_every_is_refused_by_name(tmp_path, capsys, value):
    code = main(["run", "buttons_sgxcs", "--out", str(tmp_path / "o"), "--quiet",
                 "--set", f"run.teaching_every={value}"])  # fmt: skip
    assert code == 2 and "run.teaching_every" in capsys.readouterr().err
