"""Algorithm 1, line by line: each test fails if its line is removed or changed."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.run import config as cfg
from experiments.run.build import build
from experiments.run.loop import iterate
from sgxcs.agent import AgentConfig, SociallyGuidedAgent
from sgxcs.config import XCSConfig
from sgxcs.contingency import CountContingency
from sgxcs.protocols import Model, Prediction
from sgxcs.xcs import XCS


class Recorder(Model):
    """A Model that records every call and predicts fixed values (the defaults of Model give
    it ``learn_targets``: a loop of ``learn_target``)."""

    def __init__(self, n_actions=3, system=None, confident=None, support=None, action=1):
        self.n_actions = n_actions
        self.calls: list[tuple] = []
        self._p = Prediction(
            np.array(system if system is not None else [1.0, 2.0, 3.0]),
            np.array(confident if confident is not None else [10.0, 20.0, 30.0]),
            np.array(support if support is not None else [True, True, True]),
        )
        self._action = action

    def predict(self, state):
        self.calls.append(("predict", tuple(state)))
        return self._p

    def act(self, state, explore):
        self.calls.append(("act", tuple(state), explore))
        return self._action

    def learn(self, state, action, reward, next_state, done, *, ga=True):
        nxt = None if next_state is None else tuple(next_state)
        self.calls.append(("learn", tuple(state), action, reward, nxt, done))

    def learn_target(self, state, action, target, *, experience=True, ga=False, weight=1.0):
        self.calls.append(("learn_target", tuple(state), action, target, experience, ga))

    def size(self):
        return 0

    def names(self):
        return [c[0] for c in self.calls]


S = np.array([1, 0, 0, 1], dtype=np.int8)
S2 = np.array([0, 1, 1, 0], dtype=np.int8)
SIG = np.array([1, 0, 1], dtype=np.int8)


def agent(**cfg_kw):
    task, social = Recorder(), Recorder()
    return (
        SociallyGuidedAgent(task, social, CountContingency(), AgentConfig(**cfg_kw)),
        task,
        social,
    )


def test_lines_2_4_signal_updates_contingency_only_when_given_and_learning():
    a, task, social = agent()
    a.step(S, None, explore=True, learn=True)
    assert not a.contingency.knows(S)
    a.feedback(0.0, S2, False, learn=True)
    a.step(S, SIG, explore=True, learn=False)  # a test problem hears nothing
    assert not a.contingency.knows(S)
    a.feedback(0.0, S2, False, learn=False)
    a.step(S, SIG, explore=True, learn=True)
    assert a.contingency.knows(S)
    assert a.contingency.observations == 1


def test_line_5_contingency_answers_a_state_seen_once_with_its_signal():
    c = CountContingency()
    c.observe(S, SIG)
    assert np.array_equal(c.social_state(S), SIG)
    assert c.social_state(S2) is None


def test_lines_7_11_bootstrap_every_supported_action_with_the_confident_prediction():
    task = Recorder()
    social = Recorder(confident=[10.0, 20.0, 30.0], support=[True, False, True])
    a = SociallyGuidedAgent(task, social, CountContingency())
    a.step(S, SIG, explore=True, learn=True)
    boots = [c for c in task.calls if c[0] == "learn_target"]
    assert boots == [
        ("learn_target", tuple(S), 0, 10.0, True, False),
        ("learn_target", tuple(S), 2, 30.0, True, False),
    ]
    assert social.calls[0] == ("predict", tuple(SIG))  # line 8: prediction of the social state
    # the bootstrap comes before the action (line 13)
    assert task.names() == ["learn_target", "learn_target", "act"]


def test_bootstrap_options_system_prediction_and_experience_ga_flags():
    task = Recorder()
    social = Recorder(system=[1.0, 2.0, 3.0])
    a = SociallyGuidedAgent(
        task,
        social,
        CountContingency(),
        AgentConfig(bootstrap_prediction="system", bootstrap_experience=False, bootstrap_ga=True),
    )
    a.step(S, SIG, explore=False, learn=True)
    boots = [c for c in task.calls if c[0] == "learn_target"]
    assert [c[3] for c in boots] == [1.0, 2.0, 3.0]
    assert all(c[4] is False and c[5] is True for c in boots)


def test_lines_7_11_bootstrap_uses_the_remembered_signal_when_the_teacher_is_silent():
    a, task, social = agent()
    a.step(S, SIG, explore=True, learn=True)
    a.feedback(0.0, S2, False, learn=True)
    task.calls.clear()
    a.step(S, None, explore=True, learn=True)  # silent now: the contingency remembers
    assert task.names().count("learn_target") == 3


def test_line_13_action_from_the_task_model_with_the_explore_flag():
    a, task, _ = agent()
    assert a.step(S, None, explore=False, learn=True) == 1
    assert task.calls[-1] == ("act", tuple(S), False)


def test_line_15_task_model_learns_the_transition():
    a, task, _ = agent()
    a.step(S, None, explore=True, learn=True)
    a.feedback(1000.0, S2, True, learn=True)
    assert task.calls[-1] == ("learn", tuple(S), 1, 1000.0, tuple(S2), True)


def test_lines_17_18_social_model_learns_only_with_a_social_state():
    a, task, social = agent()
    a.step(S, None, explore=True, learn=True)
    a.feedback(-1000.0, S2, True, learn=True)
    assert "learn" not in social.names()
    a.step(S, SIG, explore=True, learn=True)
    a.feedback(-1000.0, S2, False, learn=True)
    # single-step in reward mode, even when the task problem goes on
    assert social.calls[-1] == ("learn", tuple(SIG), 1, -1000.0, None, True)


def test_test_problems_learn_nothing():
    a, task, social = agent()
    a.step(S, SIG, explore=True, learn=True)
    a.feedback(0.0, S2, False, learn=True)
    task.calls.clear()
    social.calls.clear()
    a.step(S, SIG, explore=False, learn=False)
    a.feedback(1000.0, S2, True, learn=False)
    assert task.names() == ["act"]
    assert social.calls == []


def test_qvalue_mode_target_discounts_the_next_social_state_value():
    task = Recorder()
    social = Recorder(system=[5.0, 100.0, 7.0])
    a = SociallyGuidedAgent(task, social, CountContingency(), AgentConfig(social_mode="qvalue"))
    a.contingency.observe(S2, np.array([0, 0, 1], dtype=np.int8))
    a.step(S, SIG, explore=True, learn=True)
    a.feedback(0.0, S2, False, learn=True)
    last = social.calls[-1]
    assert last[0] == "learn_target" and last[2] == 1
    assert last[3] == pytest.approx(0.0 + 0.7 * 100.0)
    # at the end of the problem the target is the reward
    a.step(S, SIG, explore=True, learn=True)
    a.feedback(1000.0, S2, True, learn=True)
    assert social.calls[-1] == ("learn", tuple(SIG), 1, 1000.0, None, True)


def test_agent_refuses_bad_wiring_and_options():
    with pytest.raises(ValueError, match="give both or neither"):
        SociallyGuidedAgent(Recorder(), Recorder(), None)
    with pytest.raises(ValueError, match="actions"):
        SociallyGuidedAgent(Recorder(3), Recorder(4), CountContingency())
    with pytest.raises(ValueError, match="social_mode='q'"):
        AgentConfig(social_mode="q")
    with pytest.raises(ValueError, match="unknown agent option"):
        AgentConfig.from_dict({"bootstrap": True})
    with pytest.raises(RuntimeError):
        SociallyGuidedAgent(Recorder()).feedback(0.0, S, True, learn=True)


def test_xcs_learn_target_moves_the_action_set_toward_the_target():
    x = XCS(4, 2, XCSConfig(N=50, p_hash=0.0), seed=1)
    x.predict(S)  # covering: one classifier per action, condition = S
    for _ in range(30):
        x.learn_target(S, 0, 500.0)
    p = x.predict(S)
    assert p.confident[0] == pytest.approx(500.0)
    assert p.system[1] == pytest.approx(0.0)
    assert x.time == 0  # a bootstrap is not a time step


def test_xcs_learn_targets_equals_the_loop_of_learn_target():
    rng = np.random.default_rng(0)
    states = rng.integers(0, 2, (200, 6)).astype(np.int8)
    for ga in (False, True):
        one = XCS(6, 3, XCSConfig(N=60), seed=5)
        many = XCS(6, 3, XCSConfig(N=60), seed=5)
        for k, s in enumerate(states):
            targets = np.array([k % 7 * 100.0, -50.0, 1000.0])
            mask = np.array([True, k % 2 == 0, True])
            for a in range(3):
                if mask[a]:
                    one.learn_target(s, a, targets[a], ga=ga)
            many.learn_targets(s, targets, mask, ga=ga)
        assert one.to_dict() == many.to_dict()


def _trials(name, sets, seed=3):
    c = cfg.load(name, sets)
    return [t.row() for t in iterate(build(c, seed))]


def test_silent_teacher_makes_sgxcs_exactly_xcs():
    sets = ["run.problems=300"]
    xcs = _trials("buttons_xcs", sets)
    silent = _trials("buttons_sgxcs", sets + ['teacher.kind="silent"'])
    assert xcs == silent


def test_teacher_changes_the_run():
    sets = ["run.problems=300"]
    assert _trials("buttons_xcs", sets) != _trials("buttons_sgxcs", sets)


def test_prediction_record_best_action_and_max_value_skip_unsupported_actions():
    p = Prediction(
        np.array([5.0, 9.0, 7.0]), np.array([5.0, 9.0, 7.0]), np.array([True, False, True])
    )
    assert p.best_action() == 2 and p.max_value() == 7.0 and p.n_actions == 3
    empty = Prediction(np.zeros(2), np.zeros(2), np.zeros(2, dtype=bool))
    assert empty.max_value() == 0.0
