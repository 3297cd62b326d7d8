"""The learned contingency (neural.contingency): it learns a fixed mapping exactly, answers None
by its documented rule, assigns its vocabulary on first sight, round-trips through save / load
and is reproducible from its seed."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from neural.contingency import LearnedContingency, LearnedContingencyParams, build  # noqa: E402
from sgxcs.protocols import Contingency  # noqa: E402

pytestmark = pytest.mark.neural

NOD = np.array([1, 0, 1, 0], dtype=np.int8)
SHAKE = np.array([0, 1, 1, 0], dtype=np.int8)


def state(*ones: int, n: int = 8) -> np.ndarray:
    x = np.zeros(n, dtype=np.int8)
    x[list(ones)] = 1
    return x


S1, S2, S3 = state(0, 4), state(1, 5), state(2, 6)
FAR = state(3, 7)  # distance 4 from each of S1, S2, S3


def train(model: LearnedContingency, pairs, n: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for k in rng.integers(len(pairs), size=n):
        model.observe(*pairs[k])


def test_learns_a_fixed_mapping_and_answers_with_the_signal_given():
    model = LearnedContingency(8, seed=0)
    assert isinstance(model, Contingency)
    train(model, [(S1, NOD), (S2, SHAKE), (S3, SHAKE)], 150)
    np.testing.assert_array_equal(model.social_state(S1), NOD)
    np.testing.assert_array_equal(model.social_state(S2), SHAKE)
    np.testing.assert_array_equal(model.social_state(S3), SHAKE)
    p = [v for _, v in model.probabilities(S1)]
    assert len(p) == 2 and sum(p) == pytest.approx(1.0)
    assert max(p) > 0.95
    assert len(model) == 3 and model.knows(S1)


def test_none_rule_hamming_distance_to_the_nearest_observed_state():
    model = LearnedContingency(8, LearnedContingencyParams(max_distance=2), seed=0)
    assert model.social_state(S1) is None and model.distance(S1) is None  # nothing seen
    train(model, [(S1, NOD), (S2, SHAKE)], 60)
    near = state(0, 5)  # one feature of S1 changed: distance 2
    assert model.distance(near) == 2 and model.social_state(near) is not None
    assert model.distance(FAR) == 4 and model.social_state(FAR) is None
    assert not model.knows(FAR)
    strict = LearnedContingency(8, LearnedContingencyParams(max_distance=0), seed=0)
    train(strict, [(S1, NOD)], 10)
    assert strict.social_state(near) is None and strict.social_state(S1) is not None


def test_none_rule_min_probability():
    sure = LearnedContingencyParams(max_distance=8, min_probability=0.99)
    model = LearnedContingency(8, sure, seed=0)
    model.observe(S1, NOD)
    model.observe(S1, SHAKE)  # two signals, one observation each: nowhere near 0.99
    assert model.social_state(S1) is None


def test_vocabulary_on_first_sight_and_its_cap():
    model = LearnedContingency(8, LearnedContingencyParams(vocabulary=2), seed=0)
    model.observe(S1, "nod 1")
    model.observe(S2, "shake 1")
    assert [s for s, _ in model.probabilities(S1)] == ["nod 1", "shake 1"]
    model.observe(S3, "nod 1")  # a known signal: fine
    with pytest.raises(ValueError, match="vocabulary=2"):
        model.observe(S3, "shake 2")
    with pytest.raises(ValueError, match="signal is None"):
        model.observe(S3, None)
    with pytest.raises(ValueError, match="shape"):
        model.observe(np.zeros(3), "nod 1")


def test_same_seed_same_answers(tmp_path):
    pairs = [(S1, NOD), (S2, SHAKE), (S3, NOD)]
    a, b, c = (LearnedContingency(8, seed=s) for s in (4, 4, 5))
    for m in (a, b, c):
        train(m, pairs, 40)
    pa, pb, pc = (np.array([v for _, v in m.probabilities(FAR)]) for m in (a, b, c))
    np.testing.assert_array_equal(pa, pb)
    assert not np.array_equal(pa, pc)


def test_save_load_round_trip_continues_exactly(tmp_path):
    pairs = [(S1, NOD), (S2, SHAKE), (S3, NOD)]
    a = LearnedContingency(8, LearnedContingencyParams(hidden=(16,)), seed=1)
    train(a, pairs, 30)
    a.save(tmp_path / "c.pt")
    b = LearnedContingency(8, seed=9)
    b.load(tmp_path / "c.pt")
    assert b.params == a.params and len(b) == len(a) and b.observations == a.observations

    def probs(m, s):
        return [v for _, v in m.probabilities(s)]

    for s in (S1, S2, S3, FAR):
        assert probs(b, s) == probs(a, s) and len(probs(a, s)) == 2
        assert b.distance(s) == a.distance(s)
        np.testing.assert_array_equal(b.social_state(s), a.social_state(s))
    train(a, pairs, 20, seed=3)
    train(b, pairs, 20, seed=3)
    assert probs(a, FAR) == probs(b, FAR)
    with pytest.raises(ValueError, match="n_inputs=8, this model has n_inputs=9"):
        LearnedContingency(9).load(tmp_path / "c.pt")


def test_unknown_options_refused_by_name():
    with pytest.raises(ValueError, match=r"unknown learned contingency parameter\(s\) \['k'\]"):
        build({"k": 3}, 8, 4, 0)
    with pytest.raises(ValueError, match="max_distance"):
        build({"max_distance": -1}, 8, 4, 0)
    assert build({"hidden": [8, 8]}, 8, 4, 0).params.hidden == (8, 8)


def test_answers_like_the_count_based_one_on_the_paper_teacher():
    """All 25 reachable task states of the button task, the paper's teacher: after training the
    learned model gives every state the signal the count-based model gives it."""
    import gymnasium as gym

    import envs  # noqa: F401
    from envs import SignalEncoder, TaskStateEncoder, Teacher
    from sgxcs.contingency import CountContingency

    env = gym.make("sgxcs/ButtonPress-v0")
    env.reset(seed=0)
    teacher, enc, sig = Teacher.for_env(env), TaskStateEncoder(5), SignalEncoder(5)
    u = env.unwrapped
    states = [np.array([u.colours[t], u.shapes[t], g]) for t in range(5) for g in range(5)]
    learned, counts = LearnedContingency(15, seed=0), CountContingency()
    rng = np.random.default_rng(0)
    for k in rng.integers(25, size=600):
        x, s = enc(states[k]), sig(teacher.correct_signal(states[k]))
        learned.observe(x, s)
        counts.observe(x, s)
    for obs in states:
        np.testing.assert_array_equal(learned.social_state(enc(obs)), counts.social_state(enc(obs)))
