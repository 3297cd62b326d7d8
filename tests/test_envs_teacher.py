"""Simulated teachers: the paper's default, its options, and the RBXCS / silent teachers."""

import numpy as np
import pytest

from envs.buttons import ButtonPressEnv
from envs.teacher import BaseTeacher, Signal, SilentTeacher, TaskStateTeacher, Teacher


def make(seed=0, n_buttons=5, **options):
    env = ButtonPressEnv(n_buttons=n_buttons)
    env.reset(seed=seed)
    return env, Teacher.for_env(env, seed=seed, **options)


def states(env):
    """Every task state of the current target: (colour, shape, gaze) for each gaze."""
    t = env.target
    return [np.array([env.colours[t], env.shapes[t], g]) for g in range(env.n_buttons)]


def test_default_signals():
    env, teacher = make()
    for seed in range(10):
        env.reset(seed=seed)
        t = env.target
        for state in states(env):
            expected = Signal("nod" if state[2] == t else "shake", t)
            assert teacher.signal(state) == expected
    assert teacher.signals_given == 50


def test_signal_tracks_the_env_through_a_wrapper():
    import gymnasium as gym

    env = gym.make("sgxcs/ButtonPress-v0")
    teacher = Teacher.for_env(env)
    obs, info = env.reset(seed=4)
    assert teacher.signal(obs).pointing == info["target"]
    assert teacher.signal(obs).head == ("nod" if info["gaze"] == info["target"] else "shake")


def test_inverted_swaps_nod_and_shake():
    env, teacher = make(inverted=True)
    t = env.target
    for state in states(env):
        assert teacher.signal(state) == Signal("shake" if state[2] == t else "nod", t)


def test_engagement_zero_never_signals():
    env, teacher = make(engagement=0.0)
    for _ in range(100):
        env.reset()
        assert all(teacher.signal(s) is None for s in states(env))
    assert teacher.signals_given == 0


def test_engagement_rate():
    env, teacher = make(seed=1, engagement=0.3)
    state = states(env)[0]
    given = sum(teacher.signal(state) is not None for _ in range(5000))
    assert abs(given / 5000 - 0.3) < 0.03


@pytest.mark.parametrize("consistency", [0.0, 0.5, 0.8])
def test_consistency_error_rate(consistency):
    env, teacher = make(seed=2, consistency=consistency)
    t = env.target
    draws = 5000
    errors = 0
    wrong_pointing = []
    for i in range(draws):
        state = states(env)[i % env.n_buttons]
        right = Signal("nod" if state[2] == t else "shake", t)
        sig = teacher.signal(state)
        if sig != right:
            errors += 1
            assert sig.head != right.head  # a wrong signal flips the head ...
            assert sig.pointing != t  # ... and points elsewhere
            wrong_pointing.append(sig.pointing)
    assert abs(errors / draws - (1 - consistency)) < 0.03
    if wrong_pointing:
        counts = np.bincount(wrong_pointing, minlength=5)
        others = np.delete(counts, t)
        assert counts[t] == 0 and others.min() > 0.8 * others.mean()


def test_seeded_teachers_agree():
    a = make(seed=9, consistency=0.5, engagement=0.5)[1]
    b = make(seed=9, consistency=0.5, engagement=0.5)[1]
    state = states(a.env)[0]
    assert [a.signal(state) for _ in range(200)] == [b.signal(state) for _ in range(200)]


def test_budget_stops_signalling():
    env, teacher = make(budget=3)
    state = states(env)[0]
    signals = [teacher.signal(state) for _ in range(10)]
    assert all(s is not None for s in signals[:3])
    assert all(s is None for s in signals[3:])
    assert teacher.signals_given == 3 and teacher.budget_left == 0
    teacher.reset_budget()
    assert teacher.signals_given == 0 and teacher.signal(state) is not None
    assert make(budget=0)[1].signal(state) is None


def test_ask_for_help_signals_only_when_the_contingency_is_empty():
    env, teacher = make(ask_for_help=True)
    state = states(env)[0]
    assert teacher.signal(state, contingency_knows=True) is None
    assert teacher.signal(state, contingency_knows=False) is not None
    assert teacher.signal(state) is not None
    assert teacher.signals_given == 2
    plain = make()[1]
    assert plain.signal(state, contingency_knows=True) is not None


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"engagement": 1.5}, r"engagement=1\.5 is not valid; expected a probability in \[0, 1\]"),
        ({"engagement": -0.1}, "engagement=-0.1"),
        ({"consistency": float("nan")}, "consistency=nan"),
        ({"consistency": "high"}, "consistency='high'"),
        ({"budget": -1}, "budget=-1 is not valid; expected an integer >= 0"),
        ({"budget": 2.5}, "budget=2.5"),
        ({"n_buttons": 1}, "n_buttons=1"),
        ({"inverted": "yes"}, "inverted='yes' is not valid; expected True or False"),
        ({"ask_for_help": 1}, "ask_for_help=1"),
    ],
)
def test_bad_options_refused(options, message):
    with pytest.raises(ValueError, match=message):
        Teacher(**options)


def test_bad_use_refused():
    env = ButtonPressEnv(n_buttons=4)
    with pytest.raises(ValueError, match="does not match"):
        Teacher(5, env=env)
    env.reset(seed=0)
    teacher = Teacher.for_env(env)
    with pytest.raises(ValueError, match=r"shape \(2,\); expected \(3,\)"):
        teacher.signal([0, 1])
    with pytest.raises(ValueError, match="out of range"):
        teacher.signal([0, 1, 4])
    with pytest.raises(RuntimeError, match="for_env"):
        Teacher().signal([0, 0, 0])
    with pytest.raises(ValueError, match="head='wink'"):
        Signal("wink", 0)
    with pytest.raises(ValueError, match="pointing=-1"):
        Signal("nod", -1)


def test_task_state_teacher_returns_the_state():
    teacher = TaskStateTeacher()
    for state in ([1, 2, 3], np.array([4, 0, 2])):
        assert teacher.signal(state) == tuple(int(v) for v in state)
        assert teacher.signal(state, contingency_knows=True) == tuple(int(v) for v in state)
    assert teacher.signals_given == 4
    teacher.reset_budget()
    assert teacher.signals_given == 0


def test_silent_teacher():
    teacher = SilentTeacher()
    assert teacher.signal([0, 0, 0]) is None
    assert teacher.signal([0, 0, 0], contingency_knows=True) is None
    assert teacher.signals_given == 0
    teacher.reset_budget()


def test_all_teachers_share_the_interface():
    for teacher in (Teacher(), TaskStateTeacher(), SilentTeacher()):
        assert isinstance(teacher, BaseTeacher)
        assert teacher.signals_given == 0
        teacher.reset_budget()
