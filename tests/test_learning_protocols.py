"""The learning protocols of the runner: what exploit problems learn, and how learning problems
explore (``run.exploit_learning``, ``run.exploration``)."""

import pytest

from experiments.run import config as cfg
from experiments.run.build import build
from experiments.run.loop import iterate


def spied(name: str, overrides: list[str], seed: int = 0):
    """Run ``name`` and record, per problem, the calls the Task Model received."""
    config = cfg.load(name, overrides)
    run = build(config, seed)
    model = run.agent.task_model
    calls: list[tuple] = []
    act, learn = model.act, model.learn

    def spy_act(state, explore):
        calls.append(("act", bool(explore)))
        return act(state, explore)

    def spy_learn(*args, **kw):
        calls.append(("learn", kw.get("ga", True)))
        return learn(*args, **kw)

    model.act, model.learn = spy_act, spy_learn
    per_problem = []
    for trial in iterate(run):
        per_problem.append((trial.mode, list(calls)))
        calls.clear()
    return per_problem


@pytest.mark.parametrize(
    ("mode", "expected"), [("none", set()), ("update", {False}), ("full", {True})]
)
def test_exploit_learning_modes(mode, expected):
    problems = spied("woods2", ["run.problems=40", f'run.exploit_learning="{mode}"'])
    for trial_mode, calls in problems:
        acts = {e for c, e in calls if c == "act"}
        learns = {g for c, g in calls if c == "learn"}
        if trial_mode == "exploit":
            assert acts == {False} and learns == expected
        else:
            assert acts == {True} and learns == {True}


def test_boolean_exploit_learning_still_means_full_or_none():
    assert cfg.load("mux6", ["run.exploit_learning=true"])["run"]["exploit_learning"] == "full"
    assert cfg.load("mux6", ["run.exploit_learning=false"])["run"]["exploit_learning"] == "none"


def test_epsilon_greedy_explores_about_epsilon_of_the_steps():
    problems = spied("mux6", ["run.problems=4000", 'run.exploration="epsilon_greedy"',
                              "run.epsilon=0.25"])  # fmt: skip
    explore = [e for m, calls in problems if m == "explore" for c, e in calls if c == "act"]
    assert len(explore) == 2000
    assert 0.2 < sum(explore) / len(explore) < 0.3
    assert all(not e for m, calls in problems if m == "exploit" for c, e in calls if c == "act")


def test_biased_exploration_decides_per_learning_problem():
    problems = spied("woods2", ["run.problems=400", 'run.exploration="biased"',
                                "run.p_explore=0.3"])  # fmt: skip
    flags = [{e for c, e in calls if c == "act"} for m, calls in problems if m == "explore"]
    assert all(len(f) == 1 for f in flags)  # a whole problem explores, or none of it
    share = sum(True in f for f in flags) / len(flags)
    assert 0.2 < share < 0.4


def test_exploration_is_reproducible():
    overrides = ["run.problems=200", 'run.exploration="epsilon_greedy"', "run.epsilon=0.5"]
    assert spied("mux6", overrides, seed=3) == spied("mux6", overrides, seed=3)
    assert spied("mux6", overrides, seed=3) != spied("mux6", overrides, seed=4)


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ('run.exploit_learning="sometimes"', "run.exploit_learning='sometimes'"),
        ('run.exploration="greedy"', "run.exploration='greedy'"),
        ("run.epsilon=1.5", "run.epsilon=1.5"),
        ("run.p_explore=-0.1", "run.p_explore=-0.1"),
        ('run.epsilon="x"', "expected float or int"),
    ],
)
def test_bad_protocol_values_are_refused_by_name(override, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace(".", r"\.")):
        cfg.load("mux6", [override])
