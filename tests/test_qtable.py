"""Tabular Q-learning (sgxcs.qtable): exact values on a tiny chain, the Model protocol, save /
load, seeds, parameter checks, and the button task."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sgxcs.protocols import Model
from sgxcs.qtable import QTable, QTableParams, build

A = np.array([1, 0], dtype=np.int8)
B = np.array([0, 1], dtype=np.int8)


def chain(model: QTable, sweeps: int) -> None:
    """A: action 0 ends with 1000, action 1 goes to B (reward 0); B: action 0 ends with -1000,
    action 1 ends with 1000. Q*(A) = [1000, 700], Q*(B) = [-1000, 1000] with gamma 0.7."""
    for _ in range(sweeps):
        model.learn(B, 0, -1000.0, None, True)
        model.learn(B, 1, 1000.0, None, True)
        model.learn(A, 0, 1000.0, None, True)
        model.learn(A, 1, 0.0, B, False)


def test_learns_the_exact_q_values_of_a_tiny_chain():
    q = QTable(2, 2, QTableParams(alpha=0.5, gamma=0.7))
    chain(q, 60)
    np.testing.assert_allclose(q.predict(A).system, [1000, 700], atol=1e-6)
    np.testing.assert_allclose(q.predict(B).system, [-1000, 1000], atol=1e-6)
    assert q.act(A, explore=False) == 0 and q.act(B, explore=False) == 1
    assert q.size() == 4 and len(q) == 2


def test_prediction_record_and_protocol():
    q = QTable(2, 3, QTableParams(q_init=10.0))
    assert isinstance(q, Model)
    p = q.predict(A)
    np.testing.assert_array_equal(p.system, [10, 10, 10])
    np.testing.assert_array_equal(p.confident, p.system)
    assert p.support.all() and p.support.dtype == bool
    assert q.size() == 0  # predicting creates nothing


def test_learn_target_moves_toward_the_target_and_ignores_xcs_keywords():
    q = QTable(2, 2, QTableParams(alpha=0.2))
    q.learn_target(A, 1, 500.0, experience=False, ga=True)
    assert q.predict(A).system[1] == pytest.approx(100.0)
    for _ in range(200):
        q.learn_target(A, 1, 500.0)
    assert q.predict(A).system[1] == pytest.approx(500.0)


def test_exploration_is_uniform_and_seeded():
    a, b = QTable(2, 4, seed=3), QTable(2, 4, seed=3)
    acts = [a.act(A, explore=True) for _ in range(400)]
    assert acts == [b.act(A, explore=True) for _ in range(400)]
    assert set(acts) == {0, 1, 2, 3}
    greedy = QTable(2, 4, QTableParams(epsilon=0.0), seed=3)
    greedy.learn_target(A, 2, 5.0)
    assert {greedy.act(A, explore=True) for _ in range(50)} == {2}


def test_save_load_round_trip(tmp_path):
    q = QTable(2, 2, QTableParams(alpha=0.3), seed=1)
    chain(q, 5)
    q.act(A, explore=True)
    q.save(tmp_path / "q.json")
    r = QTable(2, 2, seed=99)
    r.load(tmp_path / "q.json")
    assert r.params == q.params and r.to_dict() == q.to_dict()
    for s in (A, B):
        np.testing.assert_array_equal(r.predict(s).system, q.predict(s).system)
    assert [r.act(A, True) for _ in range(20)] == [q.act(A, True) for _ in range(20)]
    with pytest.raises(ValueError, match="n_inputs"):
        QTable(3, 2).load(tmp_path / "q.json")
    with pytest.raises(ValueError, match="n_actions"):
        QTable(2, 3).load(tmp_path / "q.json")
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not an sgxcs Q-table"):
        r.load(tmp_path / "bad.json")


def test_checks():
    with pytest.raises(ValueError, match=r"unknown Q-table parameter\(s\) \['lr'\]"):
        build({"lr": 0.1}, 2, 2, 0)
    with pytest.raises(ValueError, match="alpha"):
        QTableParams(alpha=1.5)
    q = QTable(2, 2)
    with pytest.raises(ValueError, match="shape"):
        q.predict(np.zeros(3, dtype=np.int8))
    with pytest.raises(ValueError, match="other than 0 and 1"):
        q.predict(np.array([2, 0]))
    with pytest.raises(ValueError, match="action"):
        q.learn(A, 2, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        q.learn(A, 0, float("nan"))
    with pytest.raises(ValueError, match="next_state"):
        q.learn(A, 0, 0.0, None, False)


def test_button_task_converges(tmp_path):
    from experiments.run import config as cfg
    from experiments.run.execute import execute

    config = cfg.load("buttons_qtable", ["run.problems=3000"])
    summary = execute(config, 0, tmp_path / "run", progress=False)
    assert summary["headline"]["problems_to_convergence"] is not None
    assert summary["headline"]["final_macro"] == 25 * 6  # the 25 reachable task states


def test_learn_targets_is_the_loop_of_learn_target():
    a, b = QTable(2, 3, seed=0), QTable(2, 3, seed=0)
    targets, mask = np.array([100.0, -50.0, 7.0]), np.array([True, False, True])
    a.learn_targets(A, targets, mask, experience=True, ga=False)
    for k in range(3):
        if mask[k]:
            b.learn_target(A, k, targets[k])
    assert a.to_dict() == b.to_dict()
    with pytest.raises(ValueError, match="expected"):
        a.learn_targets(A, targets[:2], mask[:2])
