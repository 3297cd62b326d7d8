"""``sgxcs.guided_learn.learn_pair`` (lines 15-18 of Algorithm 1 for XCS and XCS) gives what
``task.learn`` then ``social.learn`` give: the same populations, times, random states and sets,
the same refusals, leaving the same state behind."""

from __future__ import annotations

import numpy as np
import pytest

from sgxcs.config import XCSConfig
from sgxcs.guided import READINGS
from sgxcs.guided_learn import learn_pair
from sgxcs.xcs import XCS

BOOT = (True, READINGS["all"], 1.0, False, 20.0, 10.0, True, False, 1.0)


def _pair() -> tuple[XCS, XCS]:
    return (XCS(4, 3, XCSConfig(N=30, theta_ga=2.0), seed=0),
            XCS(3, 3, XCSConfig(N=30, theta_ga=2.0), seed=1))  # fmt: skip


def _state(model: XCS) -> tuple:
    return model.to_dict(), model.time, model._checked is None


def _steps(fused: bool, n: int = 400) -> tuple:
    task, social = _pair()
    rng = np.random.default_rng(7)
    states = [np.array(b, dtype=np.int8) for b in np.ndindex(2, 2, 2, 2)]
    signals = [np.array(b, dtype=np.int8) for b in np.ndindex(2, 2, 2)]
    x = states[0]
    for i in range(n):
        s = signals[int(rng.integers(len(signals)))]
        a, _ = task.act_guided(x, bool(rng.random() < 0.5), social, s, np.ones(3, bool), BOOT)
        done = bool(rng.random() < 0.3)
        nx = states[int(rng.integers(len(states)))]
        reward = float(rng.choice([0.0, 100.0, 1000.0]))
        ga = i % 5 != 0
        if fused:
            learn_pair(task, social, x, a, reward, None if done else nx, done, s, ga=ga)
        else:
            task.learn(x, a, reward, None if done else nx, done, ga=ga)
            social.learn(s, a, reward, None, True)
        x = states[int(rng.integers(len(states)))] if done else nx
    return _state(task), _state(social)


def test_learn_pair_equals_the_two_learn_calls():
    assert _steps(True) == _steps(False)


@pytest.mark.parametrize("case", ["reward", "action", "next_state"])
def test_learn_pair_refuses_what_the_learn_calls_refuse_and_changes_nothing(case):
    task, social = _pair()
    x, s = np.array([1, 0, 1, 0], dtype=np.int8), np.array([0, 1, 1], dtype=np.int8)
    a, _ = task.act_guided(x, True, social, s, np.ones(3, bool), BOOT)
    before = _state(task)[:2], _state(social)
    args = {"reward": (x, a, float("nan"), x, False), "action": (x, 7, 1.0, x, False),
            "next_state": (x, a, 1.0, None, False)}[case]  # fmt: skip
    with pytest.raises(ValueError):
        learn_pair(task, social, *args, s)
    assert (_state(task)[:2], _state(social)) == before
    assert social._checked is s  # the Social Model's learn never ran: its trust stands


def _outside(fused: bool, action: int) -> tuple:
    task, social = _pair()
    x, s = np.array([1, 0, 1, 0], dtype=np.int8), np.array([0, 1, 1], dtype=np.int8)
    task.act(x, True)  # no act_guided: the signal was not checked for the social learn
    other = x.copy()  # the same state in another array
    if fused:
        learn_pair(task, social, other, action, 10.0, None, True, s)
    else:
        task.learn(other, action, 10.0, None, True)
        social.learn(s, action, 10.0, None, True)
    return _state(task), _state(social)


@pytest.mark.parametrize("action", [0, 1, 2])
def test_learn_pair_outside_the_common_case_makes_the_two_calls(action):
    assert _outside(True, action) == _outside(False, action)
