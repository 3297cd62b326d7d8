"""The neural models' fast path (neural._torch, neural._qnet) gives bit for bit what the module
path gave: the lean forward pass, gradient clearing and clipping, the foreach Adam step, target
copies and cached input checks each against torch's own; whole models against the models as
they were (tests/neural_reference.py), files saved by those included."""

from __future__ import annotations

import copy

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from neural_reference import SlowContingency, SlowDQN, SlowSocialMLP  # noqa: E402

from neural._torch import (  # noqa: E402
    BitInputs,
    adam_step,
    bits,
    clip_grad_norm,
    copy_parameters,
    forward,
    linear_layers,
    mlp,
    plain_adam,
)
from neural.contingency import LearnedContingency, LearnedContingencyParams  # noqa: E402
from neural.dqn import DQN, DQNParams  # noqa: E402
from neural.social import SocialMLP, SocialMLPParams  # noqa: E402

pytestmark = pytest.mark.neural


def equal_tensors(a, b) -> bool:
    return all(x.dtype == y.dtype and torch.equal(x, y) for x, y in zip(a, b, strict=True))


def random_grads(net, gen: torch.Generator, scale: float) -> None:
    for p in net.parameters():
        p.grad = torch.randn(p.shape, generator=gen) * scale


# -- the pieces ----------------------------------------------------------------------------------
@pytest.mark.parametrize("hidden", [(64, 64), (32,), (5, 3, 4)])
def test_forward_is_the_modules_forward_values_and_gradients(hidden):
    net, same = mlp(15, hidden, 6, seed=1), mlp(15, hidden, 6, seed=1)
    layers = linear_layers(same)
    gen = torch.Generator().manual_seed(0)
    for shape in [(15,), (1, 15), (32, 15), (7, 15)]:
        x = torch.randint(0, 2, shape, generator=gen).float()
        with torch.no_grad():
            assert torch.equal(net(x), forward(layers, x))
        w = torch.randn(net(x).shape, generator=gen)
        (net(x) * w).sum().backward()
        (forward(layers, x) * w).sum().backward()
        assert equal_tensors([p.grad for p in net.parameters()],
                             [p.grad for p in same.parameters()])  # fmt: skip


def test_linear_layers_refuses_a_network_that_is_not_an_mlp():
    with pytest.raises(ValueError, match="expected an mlp"):
        linear_layers(torch.nn.Sequential(torch.nn.Linear(3, 3), torch.nn.Tanh(),
                                          torch.nn.Linear(3, 2)))  # fmt: skip
    with pytest.raises(ValueError, match="expected an mlp"):
        linear_layers(torch.nn.Sequential(torch.nn.Linear(3, 3), torch.nn.ReLU()))


@pytest.mark.parametrize("max_norm", [10.0, 0.5, 1e-3, 3])
def test_clip_grad_norm_is_torchs_clip_grad_norm(max_norm):
    """Both regimes: the norm above max_norm (scaled down) and under it (multiplied by 1)."""
    a, b = mlp(15, (64, 64), 6, seed=2), mlp(15, (64, 64), 6, seed=2)
    gen_a, gen_b = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    for scale in [1e-4, 1e-2, 0.3, 5.0, 100.0]:
        random_grads(a, gen_a, scale)
        random_grads(b, gen_b, scale)
        torch.nn.utils.clip_grad_norm_(a.parameters(), max_norm)
        clip_grad_norm(list(b.parameters()), max_norm)
        assert equal_tensors([p.grad for p in a.parameters()], [p.grad for p in b.parameters()])


def test_adam_step_is_the_default_adam_step_parameters_moments_and_state_dict():
    a, b = mlp(15, (64, 64), 6, seed=4), mlp(15, (64, 64), 6, seed=4)
    opt_a, opt_b = torch.optim.Adam(a.parameters(), lr=1e-3), torch.optim.Adam(b.parameters(),
                                                                             lr=1e-3)  # fmt: skip
    assert plain_adam(opt_b)
    gen_a, gen_b = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
    for k in range(600):
        scale = [1e-6, 1e-3, 1.0, 30.0][k % 4]
        random_grads(a, gen_a, scale)
        random_grads(b, gen_b, scale)
        opt_a.step()
        adam_step(opt_b)
        if k == 300:  # a saved state loads and both go on alike
            opt_b = torch.optim.Adam(b.parameters(), lr=1e-3)
            opt_b.load_state_dict(copy.deepcopy(opt_a.state_dict()))  # (it keeps the tensors)
    assert equal_tensors(list(a.parameters()), list(b.parameters()))
    sa, sb = opt_a.state_dict(), opt_b.state_dict()
    assert sa["param_groups"] == sb["param_groups"] and sa["state"].keys() == sb["state"].keys()
    for k in sa["state"]:
        assert list(sa["state"][k]) == list(sb["state"][k]) == ["step", "exp_avg", "exp_avg_sq"]
        assert equal_tensors(sa["state"][k].values(), sb["state"][k].values())


def test_adam_step_skips_parameters_without_a_gradient_as_torch_does():
    a, b = mlp(4, (3,), 2, seed=6), mlp(4, (3,), 2, seed=6)
    opt_a, opt_b = torch.optim.Adam(a.parameters(), lr=0.1), torch.optim.Adam(b.parameters(),
                                                                            lr=0.1)  # fmt: skip
    for k in range(5):
        for net in (a, b):
            for i, p in enumerate(net.parameters()):
                p.grad = None if (i + k) % 3 == 0 else torch.full(p.shape, 0.1 * (k + 1))
        opt_a.step()
        adam_step(opt_b)
    assert equal_tensors(list(a.parameters()), list(b.parameters()))
    sa, sb = opt_a.state_dict()["state"], opt_b.state_dict()["state"]
    assert sa.keys() == sb.keys() and all(equal_tensors(sa[k].values(), sb[k].values()) for k in sa)


def test_plain_adam_is_only_the_default_adam():
    net = mlp(4, (3,), 2, seed=0)
    assert plain_adam(torch.optim.Adam(net.parameters(), lr=0.5))
    for other in (torch.optim.Adam(net.parameters(), weight_decay=0.1),
                  torch.optim.Adam(net.parameters(), amsgrad=True),
                  torch.optim.Adam(net.parameters(), betas=(0.8, 0.999)),
                  torch.optim.Adam(net.parameters(), foreach=False),
                  torch.optim.Adam(net.parameters(), lr=torch.tensor(0.01)),
                  torch.optim.AdamW(net.parameters()),
                  torch.optim.SGD(net.parameters(), lr=0.1)):  # fmt: skip
        assert not plain_adam(other)


def test_a_network_with_another_optimizer_steps_with_it():
    """Not plain: the model leaves the step to torch (here SGD: w -= lr * grad)."""
    m = SocialMLP(3, 2, SocialMLPParams(train_every=1, grad_clip=0.0), seed=0)
    m.optimizer = torch.optim.SGD(m.net.parameters(), lr=0.1)
    before = [p.detach().clone() for p in m.net.parameters()]
    m.learn_target(np.array([1, 0, 1]), 1, 500.0)
    grads = [p.grad for p in m.net.parameters()]
    after = list(m.net.parameters())
    assert all(torch.equal(w1, w0.add(g, alpha=-0.1)) for w0, w1, g in zip(before, after, grads))


def test_copy_parameters_is_load_state_dict():
    a, b, c = mlp(15, (64, 64), 6, seed=7), mlp(15, (64, 64), 6, seed=8), mlp(15, (64, 64), 6,
                                                                             seed=8)  # fmt: skip
    b.load_state_dict(a.state_dict())
    copy_parameters(list(c.parameters()), list(a.parameters()))
    assert equal_tensors(list(b.parameters()), list(c.parameters()))
    assert equal_tensors(list(a.parameters()), list(c.parameters()))


STATES = [np.array([1, 0, 1], dtype=np.int8), [1, 0, 1], (0, 0, 1), np.array([True, False, True]),
          np.array([1.0, -0.0, 0.0]), np.array([1, 0, 1], dtype=np.uint64),
          np.array([0, 1, 1], dtype=np.float16)]  # fmt: skip
BAD = [np.array([1, 0]), np.array([1, 2, 0]), np.array([0.5, 0, 1]), np.array(["1", "0", "1"]),
       np.array([np.nan, 0, 1]), np.array([[1, 0, 1]]), None]  # fmt: skip


def test_bit_inputs_give_what_bits_gives_and_refuse_what_it_refuses():
    inputs = BitInputs(3)
    for _ in range(2):  # the second time from the cache
        for s in STATES:
            x, t = inputs(s)
            want = bits(s, 3)
            assert x.dtype == want.dtype == np.float32 and x.tobytes() == want.tobytes()
            assert t.dtype == torch.float32 and t.numpy().tobytes() == want.tobytes()
            assert not x.flags.writeable  # shared between calls
        for s in BAD:
            with pytest.raises(ValueError) as mine:
                inputs(s)
            with pytest.raises(ValueError) as theirs:
                bits(s, 3)
            assert str(mine.value) == str(theirs.value)


def test_bit_inputs_tell_equal_bytes_of_other_dtypes_apart():
    """float16 [0, 1] and int16 [0, 15360] are the same bytes: the second is still refused."""
    inputs = BitInputs(2)
    good = np.array([0, 1], dtype=np.float16)
    bad = good.view(np.int16)
    assert good.tobytes() == bad.tobytes() and bad[1] == 15360
    inputs(good)
    with pytest.raises(ValueError, match="other than 0 and 1"):
        inputs(bad)


def test_bit_inputs_start_over_at_their_limit():
    inputs = BitInputs(4, limit=3)
    rows = [np.array(list(map(int, f"{k:04b}")), dtype=np.int8) for k in range(10)]
    for r in rows:
        x, _ = inputs(r)
        assert x.tolist() == r.tolist() and len(inputs._known) <= 3


# -- whole models against the models as they were -------------------------------------------------
def play(model, rng: np.random.Generator, n: int) -> list:
    """A random stream of every call a task or social model takes; every answer recorded."""
    out = []
    for _ in range(n):
        s = rng.integers(0, 2, model.n_inputs).astype(rng.choice([np.int8, np.float64]))
        out.append(model.act(s, explore=bool(rng.random() < 0.5)))
        done = bool(rng.random() < 0.3)
        nx = None if done else rng.integers(0, 2, model.n_inputs)
        model.learn(s, out[-1], float(rng.normal() * 1000), nx, done)
        for _ in range(int(rng.integers(0, 3))):
            model.learn_target(s, int(rng.integers(model.n_actions)), float(rng.normal() * 500))
        if isinstance(model, DQN) and rng.random() < 0.3:
            model.learn_targets(s, rng.normal(size=model.n_actions) * 300,
                                rng.random(model.n_actions) < 0.5)  # fmt: skip
        out.append(model.predict(s).system.tobytes())
    return out


def same_model(a, b) -> None:
    assert equal_tensors(list(a.net.parameters()), list(b.net.parameters()))
    if isinstance(a, DQN):
        assert equal_tensors(list(a.target_net.parameters()), list(b.target_net.parameters()))
    sa, sb = a.optimizer.state_dict()["state"], b.optimizer.state_dict()["state"]
    assert sa.keys() == sb.keys() and all(equal_tensors(sa[k].values(), sb[k].values()) for k in sa)
    assert a.updates == b.updates and a.size() == b.size()


TASK_PARAMS = [
    DQNParams(),
    DQNParams(hidden=(16,), learning_starts=5, batch_size=7, buffer_size=40, train_every=3,
              target_every=3, bootstrap_buffer_size=11, bootstrap_batch_size=5, double=True,
              epsilon=0.5, epsilon_final=0.1, epsilon_decay_steps=300, grad_clip=0.5),
    DQNParams(hidden=(8, 8), learning_starts=0, batch_size=4, buffer_size=600, train_every=700,
              bootstrap_buffer_size=100, bootstrap_batch_size=0, grad_clip=0.0),
    DQNParams(bootstrap_weight=0.0, learning_starts=20),
]  # fmt: skip


@pytest.mark.parametrize("k", range(len(TASK_PARAMS)))
def test_a_dqn_runs_bit_for_bit_as_before(k):
    fast, slow = DQN(9, 4, TASK_PARAMS[k], seed=k), SlowDQN(9, 4, TASK_PARAMS[k], seed=k)
    assert play(fast, np.random.default_rng(k), 1200) == play(slow, np.random.default_rng(k), 1200)
    same_model(fast, slow)


@pytest.mark.parametrize(
    "params",
    [
        SocialMLPParams(),
        SocialMLPParams(
            hidden=(4, 4), batch_size=3, buffer_size=9, train_every=600, gamma=0.5, grad_clip=0.01
        ),
    ],
)
def test_a_social_mlp_runs_bit_for_bit_as_before(params):
    fast, slow = SocialMLP(7, 6, params, seed=3), SlowSocialMLP(7, 6, params, seed=3)
    assert play(fast, np.random.default_rng(3), 1500) == play(slow, np.random.default_rng(3), 1500)
    same_model(fast, slow)


def observe_and_ask(c, rng: np.random.Generator, n: int) -> list:
    out = []
    for i in range(n):
        bits_signal = np.array([1, i % 2], dtype=np.int8)
        signal = ("sig", int(rng.integers(0, 12))) if i % 5 else bits_signal
        c.observe(rng.integers(0, 2, c.n_inputs), signal)
        q = rng.integers(0, 2, c.n_inputs)
        out += [repr(c.social_state(q)), c.distance(q), [p for _, p in c.probabilities(q)]]
    return out


@pytest.mark.parametrize(
    "params",
    [
        LearnedContingencyParams(),
        LearnedContingencyParams(
            hidden=(5,), batch_size=3, buffer_size=13, train_every=3, max_distance=1
        ),
    ],
)
def test_a_learned_contingency_runs_bit_for_bit_as_before(params):
    fast, slow = LearnedContingency(8, params, seed=2), SlowContingency(8, params, seed=2)
    rng_a, rng_b = np.random.default_rng(2), np.random.default_rng(2)
    assert observe_and_ask(fast, rng_a, 1000) == observe_and_ask(slow, rng_b, 1000)
    same_model(fast, slow)
    assert fast.to_dict() == slow.to_dict()


@pytest.mark.parametrize("kind", ["dqn", "mlp", "contingency"])
def test_a_file_saved_by_the_models_as_they_were_loads_and_continues_alike(kind, tmp_path):
    """The file format is unchanged: a model saved by the TorchRL-memory code loads into the
    model of today, and the two go on bit for bit alike."""
    f = tmp_path / "model.pt"
    if kind == "contingency":
        p = LearnedContingencyParams(buffer_size=40)
        slow = SlowContingency(8, p, seed=5)
        observe_and_ask(slow, np.random.default_rng(5), 150)
        slow.save(f)
        fast = LearnedContingency(8, p, seed=6)
        fast.load(f)
        assert observe_and_ask(fast, np.random.default_rng(6), 150) == observe_and_ask(
            slow, np.random.default_rng(6), 150)  # fmt: skip
    else:
        cls, slow_cls = (DQN, SlowDQN) if kind == "dqn" else (SocialMLP, SlowSocialMLP)
        p = DQNParams(buffer_size=50, learning_starts=10) if kind == "dqn" else SocialMLPParams()
        slow = slow_cls(9, 4, p, seed=5)
        play(slow, np.random.default_rng(5), 200)
        slow.save(f)
        fast = cls(9, 4, p, seed=6)
        fast.load(f)
        assert play(fast, np.random.default_rng(6), 300) == play(slow, np.random.default_rng(6),
                                                                 300)  # fmt: skip
    same_model(fast, slow)


def test_learn_targets_refuses_a_non_finite_target_after_the_rows_before_it_as_before():
    fast, slow = DQN(3, 4, TASK_PARAMS[1], seed=0), SlowDQN(3, 4, TASK_PARAMS[1], seed=0)
    targets, mask = np.array([5.0, 7.0, np.inf, 9.0]), np.array([True, True, True, True])
    errors = []
    for m in (fast, slow):
        with pytest.raises(ValueError, match="not finite") as e:
            m.learn_targets(np.array([1, 0, 1]), targets, mask)
        errors.append(str(e.value))
    assert errors[0] == errors[1] and len(fast.bootstrap) == len(slow.bootstrap) == 2
    assert play(fast, np.random.default_rng(8), 200) == play(slow, np.random.default_rng(8), 200)
    same_model(fast, slow)
