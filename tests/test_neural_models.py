"""The DQN task model and the social MLP (neural.dqn, neural.social): they learn tiny fixed
targets closely, implement the Model protocol with the Prediction record, save / load round
trips (and continue exactly), seeds make them reproducible, bad parameters are refused."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from neural.dqn import DQN, DQNParams  # noqa: E402
from neural.dqn import build as build_dqn  # noqa: E402
from neural.social import SocialMLP, SocialMLPParams  # noqa: E402
from neural.social import build as build_mlp  # noqa: E402
from sgxcs.protocols import Model  # noqa: E402

pytestmark = pytest.mark.neural

A = np.array([1, 0, 0], dtype=np.int8)
B = np.array([0, 1, 0], dtype=np.int8)
C = np.array([0, 0, 1], dtype=np.int8)


def chain(model: DQN, rng: np.random.Generator, n: int) -> None:
    """A: action 0 ends with 1000, action 1 goes to B (0); B: action 0 ends with -1000, action 1
    ends with 1000. Q*(A) = [1000, 700] and Q*(B) = [-1000, 1000] with gamma 0.7."""
    for _ in range(n):
        s = A if rng.random() < 0.5 else B
        a = int(rng.integers(2))
        if s is A and a == 1:
            model.learn(A, 1, 0.0, B, False)
        else:
            model.learn(s, a, 1000.0 if (s is A) or a == 1 else -1000.0, None, True)


FAST = dict(hidden=(32,), lr=1e-2, learning_starts=32, train_every=1, target_every=20)


def test_dqn_learns_the_q_values_of_a_tiny_chain():
    dqn = DQN(3, 2, DQNParams(**FAST), seed=0)
    chain(dqn, np.random.default_rng(0), 1200)
    np.testing.assert_allclose(dqn.predict(A).system, [1000, 700], atol=10)
    np.testing.assert_allclose(dqn.predict(B).system, [-1000, 1000], atol=10)
    assert dqn.act(A, explore=False) == 0 and dqn.act(B, explore=False) == 1


def test_dqn_learn_target_is_the_social_bootstrap():
    """Targets alone (no TD transition stored) still train once learn() schedules steps."""
    dqn = DQN(3, 3, DQNParams(**FAST, bootstrap_weight=1.0), seed=1)
    targets = {0: [500, -300, 0], 1: [-800, 900, 100]}
    for k in range(400):
        for a in range(3):
            for i, s in ((0, A), (1, B)):
                dqn.learn_target(s, a, targets[i][a], experience=True, ga=False)
        dqn.learn(C, k % 3, 0.0, None, True)  # C's transitions make the gradient steps happen
    np.testing.assert_allclose(dqn.predict(A).system, targets[0], atol=40)
    np.testing.assert_allclose(dqn.predict(B).system, targets[1], atol=40)
    np.testing.assert_allclose(dqn.predict(C).system, [0, 0, 0], atol=40)


def test_social_mlp_learns_a_fixed_reward_table():
    """Table 2's social reward function: press +1000 under a nod, -1000 under a shake, gazes 0."""
    mlp = SocialMLP(3, 3, SocialMLPParams(lr=1e-2, train_every=1), seed=2)
    table = {0: [1000, 0, 0], 1: [-1000, 0, 0], 2: [-1000, 0, 0]}
    rng = np.random.default_rng(0)
    states = (A, B, C)
    for _ in range(1000):
        i, a = int(rng.integers(3)), int(rng.integers(3))
        mlp.learn(states[i], a, table[i][a], None, True)
    for i, s in enumerate(states):
        np.testing.assert_allclose(mlp.predict(s).system, table[i], atol=30)


def test_social_mlp_learns_td_targets_through_learn_target():
    """The qvalue mode's targets: the agent gives r + gamma * max Q_S(next) as a target."""
    mlp = SocialMLP(3, 2, SocialMLPParams(lr=1e-2, train_every=2), seed=3)
    for _ in range(500):
        mlp.learn_target(A, 0, 1000.0, experience=True, ga=True)
        mlp.learn_target(A, 1, 0.7 * 1000.0)
        mlp.learn(B, 0, 0.0, A, False)  # its own bootstrap: 0 + 0.7 * max Q(A) = 700
        mlp.learn(B, 1, -1000.0, None, True)
    np.testing.assert_allclose(mlp.predict(A).system, [1000, 700], atol=30)
    np.testing.assert_allclose(mlp.predict(B).system, [700, -1000], atol=40)


@pytest.mark.parametrize("cls", [DQN, SocialMLP])
def test_prediction_record_and_protocol(cls):
    m = cls(3, 4, seed=0)
    assert isinstance(m, Model)
    p = m.predict(A)
    assert p.system.shape == p.confident.shape == p.support.shape == (4,)
    assert p.system.dtype == np.float64 and p.support.dtype == bool and p.support.all()
    np.testing.assert_array_equal(p.confident, p.system)  # documented: the same value
    assert p.confident is not p.system
    assert m.size() == sum(x.numel() for x in m.net.parameters())
    assert 0 <= m.act(A, explore=True) < 4 and 0 <= m.act(A, explore=False) < 4


def test_epsilon_schedule():
    dqn = DQN(3, 4, DQNParams(epsilon=1.0, epsilon_final=0.0, epsilon_decay_steps=100), seed=0)
    assert dqn.epsilon() == 1.0
    for _ in range(50):
        dqn.act(A, explore=True)
    assert dqn.epsilon() == pytest.approx(0.5)
    for _ in range(100):
        dqn.act(A, explore=True)
    assert dqn.epsilon() == 0.0
    greedy = dqn.act(A, explore=False)
    assert {dqn.act(A, explore=True) for _ in range(30)} == {greedy}


def drive(m, seed: int, n: int) -> list[int]:
    """A reproducible stream of acts and learning steps on a 3-state toy task."""
    rng = np.random.default_rng(seed)
    states = (A, B, C)
    acts = []
    for k in range(n):
        s = states[int(rng.integers(3))]
        a = m.act(s, explore=bool(k % 2))
        acts.append(a)
        nxt = states[int(rng.integers(3))]
        done = bool(rng.random() < 0.5)
        m.learn(s, a, float(rng.integers(-1, 2)) * 1000.0, None if done else nxt, done)
        m.learn_target(s, (a + 1) % m.n_actions, 250.0)
    return acts


@pytest.mark.parametrize("cls", [DQN, SocialMLP])
def test_same_seed_same_run_other_seed_other_run(cls):
    params = DQNParams(**FAST) if cls is DQN else SocialMLPParams(train_every=1)
    runs = []
    for seed in (5, 5, 6):
        m = cls(3, 3, params, seed=seed)
        acts = drive(m, 0, 120)
        runs.append((acts, m.predict(A).system, m.updates))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2] > 0
    assert not np.array_equal(runs[0][1], runs[2][1])


def test_seeded_model_leaves_the_global_torch_rng_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    DQN(3, 3, seed=0)
    SocialMLP(3, 3, seed=0)
    assert torch.equal(torch.rand(3), expected)


@pytest.mark.parametrize("cls", [DQN, SocialMLP])
def test_save_load_round_trip_continues_exactly(cls, tmp_path):
    params = DQNParams(**FAST) if cls is DQN else SocialMLPParams(train_every=3)
    m = cls(3, 3, params, seed=7)
    drive(m, 0, 200)
    m.save(tmp_path / "m.pt")
    r = cls(3, 3, seed=99)  # other seed, default params: all replaced by the file
    r.load(tmp_path / "m.pt")
    assert r.params == m.params
    for s in (A, B, C):
        np.testing.assert_array_equal(r.predict(s).system, m.predict(s).system)
    # the replay memories, optimizer and generators came along: both continue identically
    assert drive(r, 1, 150) == drive(m, 1, 150)
    for s in (A, B, C):
        np.testing.assert_array_equal(r.predict(s).system, m.predict(s).system)


@pytest.mark.parametrize("cls", [DQN, SocialMLP])
def test_load_refuses_other_shapes_and_files(cls, tmp_path):
    m = cls(3, 3, seed=0)
    m.save(tmp_path / "m.pt")
    before = cls(3, 3, seed=0).predict(A).system
    with pytest.raises(ValueError, match=r"n_inputs=3, this model has n_inputs=4"):
        cls(4, 3).load(tmp_path / "m.pt")
    with pytest.raises(ValueError, match=r"n_actions=3, this model has n_actions=2"):
        cls(3, 2).load(tmp_path / "m.pt")
    other = SocialMLP if cls is DQN else DQN
    with pytest.raises(ValueError, match="not a sgxcs"):
        other(3, 3).load(tmp_path / "m.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="not a readable"):
        m.load(tmp_path / "junk.pt")
    # a file whose network does not fit its own parameters is refused, the model untouched
    data = torch.load(tmp_path / "m.pt", weights_only=True)
    data["params"]["hidden"] = (7,)
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="does not fit"):
        m.load(tmp_path / "bad.pt")
    np.testing.assert_array_equal(m.predict(A).system, before)


def test_parameters_are_checked_and_unknown_keys_refused():
    with pytest.raises(ValueError, match=r"unknown DQN parameter\(s\) \['learning_rate'\]"):
        build_dqn({"learning_rate": 0.1}, 3, 2, 0)
    with pytest.raises(ValueError, match=r"unknown social MLP parameter\(s\) \['N', 'preset'\]"):
        build_mlp({"preset": "najar2015", "N": 2000}, 3, 2, 0)
    assert build_dqn({"hidden": [16, 8]}, 3, 2, 0).params.hidden == (16, 8)  # TOML lists
    for bad in ({"lr": 0}, {"gamma": 1.5}, {"hidden": ()}, {"batch_size": 0}, {"epsilon": 2},
                {"target_every": 0}, {"double": 1}, {"train_every": 1.5}):  # fmt: skip
        with pytest.raises(ValueError, match=next(iter(bad))):
            DQNParams(**bad)
    m = DQN(3, 2)
    with pytest.raises(ValueError, match="shape"):
        m.predict(np.zeros(4))
    with pytest.raises(ValueError, match="other than 0 and 1"):
        m.predict(np.array([0, 2, 0]))
    with pytest.raises(ValueError, match="action"):
        m.learn_target(A, 2, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        m.learn(A, 0, float("inf"))
    with pytest.raises(ValueError, match="next_state"):
        m.learn(A, 0, 0.0, None, False)


def test_dqn_learn_targets_is_the_loop_of_learn_target():
    a, b = DQN(3, 3, DQNParams(**FAST), seed=0), DQN(3, 3, DQNParams(**FAST), seed=0)
    targets, mask = np.array([100.0, -50.0, 7.0]), np.array([True, False, True])
    for _ in range(40):
        a.learn_targets(A, targets, mask, experience=True, ga=False)
        for k in range(3):
            if mask[k]:
                b.learn_target(A, k, targets[k])
        for m in (a, b):
            m.learn(B, 0, 1000.0, None, True)
    np.testing.assert_array_equal(a.predict(A).system, b.predict(A).system)
    with pytest.raises(ValueError, match="expected"):
        a.learn_targets(A, targets[:2], mask[:2])
