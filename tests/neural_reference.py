"""The neural models' hot path as it was before its fast path (tests/test_neural_fast_path.py,
tests/test_neural_memory.py compare against it): ``nn.Module`` calls, ``zero_grad``,
``clip_grad_norm_``, ``optimizer.step()``, ``load_state_dict`` target copies, inputs checked by
``bits`` on every call, and replay memories on TorchRL's ``ReplayBuffer``."""

from __future__ import annotations

import os

os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")  # TorchRL's INFO log, as neural._memory

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from torchrl.data import LazyTensorStorage, ReplayBuffer  # noqa: E402

from neural._memory import MAX_PENDING  # noqa: E402
from neural._torch import bits, child_seeds, finite  # noqa: E402
from neural.contingency import _PAIR, LearnedContingency  # noqa: E402
from neural.dqn import _TARGET, _TRANSITION, DQN  # noqa: E402
from neural.social import _SAMPLE, SocialMLP  # noqa: E402


class TorchRLMemory:
    """The memory as it was (a pending list flushed into a TorchRL ``ReplayBuffer`` with a
    ``LazyTensorStorage``): the reference the ring must match draw for draw."""

    def __init__(self, capacity: int, generator: torch.Generator, dtypes: dict):
        self.capacity, self.dtypes = capacity, dict(dtypes)
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(capacity), generator=generator)
        self._generator = generator
        self._pending: list[tuple] = []

    def add(self, *row):
        self._pending.append(row)
        if len(self._pending) >= MAX_PENDING:
            self.flush()

    def flush(self):
        if not self._pending:
            return None
        columns = zip(*self._pending)
        td = TensorDict(
            {name: torch.from_numpy(np.asarray(np.stack(col) if np.ndim(col[0]) else col,
                                               dtype=dtype))
             for (name, dtype), col in zip(self.dtypes.items(), columns)},
            batch_size=[len(self._pending)],
        )  # fmt: skip
        self._pending.clear()
        self.buffer.extend(td)
        return td

    def sample(self, n):
        return self.buffer.sample(n)

    def fresh_and_replay(self, k):
        fresh = self.flush()
        n = len(self.buffer)
        if n == 0:
            return None
        parts = [fresh] if fresh is not None else []
        if min(k, n):
            parts.append(self.sample(min(k, n)))
        return torch.cat(parts) if parts else None

    def stored(self):
        return len(self.buffer)

    def __len__(self):
        return min(len(self.buffer) + len(self._pending), self.capacity)

    def state_dict(self):
        self.flush()
        if len(self.buffer):
            return {"buffer": self.buffer.state_dict()}
        return {"rng": self._generator.get_state()}

    def load_state_dict(self, state):
        self._pending.clear()
        generator = torch.Generator()
        if "rng" in state:
            generator.set_state(state["rng"])
        self._generator = generator
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(self.capacity), generator=generator)
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])


class _Unchecked:
    """A model's inputs through ``bits`` on every call (no cache)."""

    def __init__(self, n: int, what: str):
        self.n, self.what = n, what

    def __call__(self, state):
        x = bits(state, self.n, self.what)
        return x, torch.from_numpy(x)


class _SlowValueNetwork:
    """The ValueNetwork methods of the module path (mixed in before DQN / SocialMLP)."""

    def _values(self, x):
        with torch.no_grad():
            out = self.net(x)
        return out.numpy().astype(np.float64) * self.params.value_scale

    def _q(self, x, a, net=None):
        net = self.net if net is None else net
        return net(x).gather(1, a.long().unsqueeze(1)).squeeze(1)

    def _step(self, loss):
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.params.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.params.grad_clip)
        self.optimizer.step()
        self.updates += 1

    def size(self):
        return int(sum(p.numel() for p in self.net.parameters()))


class SlowDQN(_SlowValueNetwork, DQN):
    def _build(self, seed):
        super()._build(seed)
        p = self.params
        self._inputs = _Unchecked(self.n_inputs, "state")
        self.transitions = TorchRLMemory(p.buffer_size, self._generator(0), _TRANSITION)
        self.bootstrap = TorchRLMemory(p.bootstrap_buffer_size, self._generator(1), _TARGET)

    def learn_targets(self, state, targets, mask, *, experience=True, ga=False, weight=1.0):
        self._unweighted(weight)
        x = self._x(state)
        targets, mask = np.asarray(targets, dtype=float), np.asarray(mask, dtype=bool)
        if targets.shape != (self.n_actions,) or mask.shape != (self.n_actions,):
            raise ValueError(
                f"targets {targets.shape} and mask {mask.shape}: expected ({self.n_actions},)"
            )
        scale = self.params.value_scale
        for a in np.flatnonzero(mask):
            self.bootstrap.add(x, int(a), finite(targets[a], "target") / scale)

    def train_step(self):
        p = self.params
        self.transitions.flush()
        losses = []
        n = self.transitions.stored()
        if n:
            b = self.transitions.sample(min(p.batch_size, n))
            with torch.no_grad():
                next_q = self.target_net(b["next_state"])
                if p.double:
                    best = self.net(b["next_state"]).argmax(1, keepdim=True)
                    next_v = next_q.gather(1, best).squeeze(1)
                else:
                    next_v = next_q.max(1).values
                y = b["reward"] + p.gamma * (1.0 - b["done"]) * next_v
            losses.append(F.mse_loss(self._q(b["state"], b["action"]), y))
        if p.bootstrap_weight > 0:
            b = self.bootstrap.fresh_and_replay(p.bootstrap_batch_size)
            if b is not None:
                losses.append(
                    p.bootstrap_weight * F.mse_loss(self._q(b["state"], b["action"]), b["target"])
                )
        else:
            self.bootstrap.flush()
        if not losses:
            return 0.0
        loss = sum(losses)
        self._step(loss)
        if self.updates % p.target_every == 0:
            self.target_net.load_state_dict(self.net.state_dict())
        return float(loss.detach())


class SlowSocialMLP(_SlowValueNetwork, SocialMLP):
    def _build(self, seed):
        super()._build(seed)
        self._inputs = _Unchecked(self.n_inputs, "state")
        self.memory = TorchRLMemory(self.params.buffer_size, self._generator(0), _SAMPLE)


class SlowContingency(LearnedContingency):
    def __init__(self, n_inputs, params=None, seed=None):
        super().__init__(n_inputs, params, seed)
        _, sample_seed = child_seeds(seed, 2)
        self._inputs = _Unchecked(self.n_inputs, "task state")
        self.memory = TorchRLMemory(self.params.buffer_size,
                                    torch.Generator().manual_seed(sample_seed), _PAIR)  # fmt: skip

    def _logits(self, x):
        return self.net(x)[..., : len(self._signals)]

    def train_step(self):
        b = self.memory.fresh_and_replay(self.params.batch_size)
        if b is None:
            return 0.0
        loss = F.cross_entropy(self._logits(b["state"]), b["signal"])
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.updates += 1
        return float(loss.detach())
