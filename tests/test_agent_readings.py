"""The readings of Algorithm 1's line 11 (``AgentConfig.bootstrap_*``): which actions are
bootstrapped, the reliability gate and the weight of a virtual update."""

from __future__ import annotations

import numpy as np
import pytest
from test_agent import S2, SIG, Recorder, S

from sgxcs.agent import AgentConfig, SociallyGuidedAgent
from sgxcs.contingency import CountContingency
from sgxcs.protocols import Prediction
from sgxcs.qtable import QTable
from sgxcs.xcs import XCS


class Social(Recorder):
    """A Social Model of fixed predictions, with reliability when given."""

    def __init__(self, confident, experience=None, error=None):
        super().__init__(n_actions=len(confident), confident=confident,
                         system=confident, support=[True] * len(confident))  # fmt: skip
        if experience is not None:
            self._p = Prediction(self._p.system, self._p.confident, self._p.support,
                                 np.array(experience), np.array(error))  # fmt: skip


def bootstrapped(config: AgentConfig, social: Recorder, steps=1, done_action=None):
    task = Recorder(n_actions=social.n_actions, action=done_action or 0)
    agent = SociallyGuidedAgent(task, social, CountContingency(), config)
    targets = []
    for _ in range(steps):
        agent.step(S, SIG, explore=True, learn=True)
        targets.append(sorted(c[2] for c in task.calls if c[0] == "learn_target"))
        task.calls.clear()
        agent.feedback(0.0, S2, done_action is not None, learn=True)
    return targets


def test_all_actions_is_the_papers_reading():
    assert bootstrapped(AgentConfig(), Social([1000.0, 0.0, 0.5, -1000.0])) == [[0, 1, 2, 3]]


def test_nonnull_skips_small_predictions():
    cfg = AgentConfig(bootstrap_actions="nonnull", bootstrap_threshold=1.0)
    assert bootstrapped(cfg, Social([1000.0, 0.0, 0.5, -1000.0])) == [[0, 3]]


def test_terminal_bootstraps_only_actions_seen_to_end_a_problem_from_that_signal():
    cfg = AgentConfig(bootstrap_actions="terminal")
    # step 1: nothing has ended a problem yet; the step's action (2) then ends it
    assert bootstrapped(cfg, Social([1.0, 2.0, 3.0]), steps=2, done_action=2) == [[], [2]]


def test_reliable_gate_needs_experience_and_small_error():
    cfg = AgentConfig(bootstrap_gate="reliable", gate_experience=20, gate_error=10.0)
    social = Social([1.0, 2.0, 3.0], experience=[25, 5, 30], error=[1.0, 0.0, 50.0])
    assert bootstrapped(cfg, social) == [[0]]


def test_reliable_gate_refuses_a_model_that_cannot_say():
    with pytest.raises(ValueError, match="experience and error"):
        bootstrapped(AgentConfig(bootstrap_gate="reliable"), Social([1.0, 2.0]))


def test_weight_reaches_a_model_that_weighs_targets_and_is_refused_by_one_that_does_not():
    class Weighed(Recorder):
        weights_targets = True

        def learn_target(self, state, action, target, *, experience=True, ga=False, weight=1.0):
            self.calls.append(("learn_target", tuple(state), action, weight))

    with pytest.raises(ValueError, match="bootstrap_weight=0.25: the task model Recorder"):
        SociallyGuidedAgent(Recorder(), Social([1.0, 2.0, 3.0]), CountContingency(),
                            AgentConfig(bootstrap_weight=0.25))  # fmt: skip
    for weight in (1.0, 0.25):
        task, social = Weighed(), Social([1.0, 2.0, 3.0])
        agent = SociallyGuidedAgent(task, social, CountContingency(),
                                    AgentConfig(bootstrap_weight=weight))  # fmt: skip
        agent.step(S, SIG, explore=True, learn=True)
        assert {c[3] for c in task.calls if c[0] == "learn_target"} == {weight}


def test_weight_scales_the_xcs_and_qtable_rates():
    x = XCS(4, 2, seed=0)
    x.learn_target(S, 0, 100.0, experience=False)  # covers, then rate beta = 0.2
    full = x.predict(S).system[0]
    y = XCS(4, 2, seed=0)
    y.learn_target(S, 0, 100.0, experience=False, weight=0.5)
    assert y.predict(S).system[0] == pytest.approx(full / 2)
    q = QTable(4, 2)
    q.learn_target(S, 1, 100.0, weight=0.5)
    assert q.predict(S).system[1] == pytest.approx(0.5 * 0.2 * 100.0)
    with pytest.raises(ValueError, match="weight"):
        q.learn_target(S, 1, 100.0, weight=0.0)


def test_xcs_prediction_carries_the_fittest_classifiers_experience_and_error():
    x = XCS(4, 2, seed=0)
    for _ in range(5):
        a = x.act(S, explore=True)
        x.learn(S, a, 100.0)
    p = x.predict(S)
    fits = [all(c == "#" or int(c) == b for c, b in zip(r.condition, S)) for r in x.rules()]
    matching = [r for r, ok in zip(x.rules(), fits) if ok]
    for a in range(2):
        if p.support[a]:
            fittest = max((r for r in matching if r.action == a), key=lambda r: r.fitness)
            assert p.experience[a] == fittest.experience and p.error[a] == fittest.error


@pytest.mark.parametrize(
    "kw",
    [
        {"bootstrap_actions": "some"},
        {"bootstrap_gate": "maybe"},
        {"bootstrap_weight": 0.0},
        {"bootstrap_weight": 1.5},
        {"bootstrap_threshold": -1.0},
        {"gate_experience": 2.5},
        {"gate_error": "x"},
    ],
)
def test_bad_readings_are_refused_by_name(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        AgentConfig(**kw)
