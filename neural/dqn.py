"""A DQN task model (Mnih et al. 2015, CleanRL-style) behind the ``sgxcs.protocols.Model``
interface, so that it swaps in for the XCS Task Model of Algorithm 1.

- ``learn(s, a, r, s', done)`` stores the transition in a replay memory (``neural._memory``: a
  ring of arrays that samples as TorchRL's ``ReplayBuffer`` did, and saves in its format); every
  ``train_every`` transitions (once ``learning_starts`` are stored) one Adam step on a random
  batch of ``batch_size``, TD target ``r + gamma * max_a' Q_target(s', a')`` (``r`` at the end of
  a problem), the target network a copy of the online one every ``target_every`` steps.
- ``learn_target(s, a, target)`` is the social bootstrap (Algorithm 1, line 11): the pair goes to
  a second replay memory of fixed targets (``bootstrap_buffer_size``, first in first out, so the
  targets of a social model that keeps learning age out), and every gradient step adds
  ``bootstrap_weight`` times the squared error of the online network on the targets given since
  the last step plus a random batch of older ones. ``experience`` and ``ga`` are accepted and
  ignored (they are XCS notions).
- ``act(s, explore)``: exploring, a uniformly random action with probability ``epsilon``
  (default 1.0: the agent's explore policy, as XCS explores; ``epsilon < 1`` or
  ``epsilon_final`` with ``epsilon_decay_steps`` give epsilon-greedy exploration), else greedy.
- ``predict``: ``confident`` is the system prediction (see ``neural._qnet``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from sgxcs.checks import count

from ._memory import Memory
from ._qnet import ValueNetwork, check_common
from ._torch import (
    MAX_ROWS,
    check_float,
    check_int,
    check_network,
    copy_parameters,
    finite,
    forward,
    linear_layers,
    load_state,
    params_from_dict,
)


@dataclass(frozen=True)
class DQNParams:
    """Every DQN hyperparameter; the defaults are the ones the button-task configs use."""

    hidden: tuple[int, ...] = (64, 64)  # widths of the hidden ReLU layers
    lr: float = 1e-3  # Adam learning rate
    gamma: float = 0.7  # discount (Table 1 of the paper)
    batch_size: int = 32  # transitions per gradient step
    buffer_size: int = 10_000  # transitions kept (first in, first out)
    learning_starts: int = 200  # transitions stored before the first gradient step
    train_every: int = 4  # transitions between gradient steps
    target_every: int = 100  # gradient steps between copies into the target network
    double: bool = False  # Double DQN target: argmax by the online net, value by the target net
    value_scale: float = 1000.0  # the network learns Q / value_scale
    epsilon: float = 1.0  # explore steps: probability of a uniformly random action
    epsilon_final: float | None = None  # linear decay of epsilon to this value ...
    epsilon_decay_steps: int = 0  # ... over this many explore steps (0: no decay)
    grad_clip: float = 10.0  # max gradient norm (0: no clipping)
    bootstrap_buffer_size: int = 3_000  # social bootstrap targets kept
    bootstrap_weight: float = 1.0  # weight of the bootstrap loss beside the TD loss
    bootstrap_batch_size: int = 32  # older bootstrap targets replayed per gradient step

    def __post_init__(self) -> None:
        check_common(self)
        check_int("learning_starts", self.learning_starts, 0)
        check_int("target_every", self.target_every, 1)
        if not isinstance(self.double, bool):
            raise ValueError(f"double={self.double!r}: expected true or false")
        check_int("bootstrap_buffer_size", self.bootstrap_buffer_size, 1, MAX_ROWS)
        check_float("bootstrap_weight", self.bootstrap_weight, 0.0, 1e6)
        check_int("bootstrap_batch_size", self.bootstrap_batch_size, 0)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DQNParams:
        return params_from_dict(cls, values, "DQN")


_TRANSITION = {
    "state": np.float32,
    "action": np.int64,
    "reward": np.float32,
    "next_state": np.float32,
    "done": np.float32,
}
_TARGET = {"state": np.float32, "action": np.int64, "target": np.float32}


class DQN(ValueNetwork):
    """DQN over ``n_inputs`` bits and ``n_actions`` actions (see the module docstring)."""

    FORMAT = "sgxcs.dqn"

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        params: DQNParams | None = None,
        seed: int | None = None,
    ):
        super().__init__(n_inputs, n_actions, params if params is not None else DQNParams(), seed)

    def _build(self, seed: int | None) -> None:
        super()._build(seed)
        p = self.params
        self.target_net = copy.deepcopy(self.net).requires_grad_(False)
        self._target_layers = linear_layers(self.target_net)
        self._target_params = list(self.target_net.parameters())
        self.transitions = Memory(p.buffer_size, self._generator(0), _TRANSITION)
        self.bootstrap = Memory(p.bootstrap_buffer_size, self._generator(1), _TARGET)
        self.steps = 0  # learn() calls so far
        self.zero_next = np.zeros(self.n_inputs, dtype=np.float32)

    # -- learning ---------------------------------------------------------------------------
    def learn(
        self,
        state: Any,
        action: int,
        reward: float,
        next_state: Any = None,
        done: bool = True,
        *,
        ga: bool = True,
    ) -> None:
        """Store the transition; train every ``train_every`` transitions (module docstring)."""
        x, a = self._check(state, action)
        r = finite(reward, "reward") / self.params.value_scale
        if done:
            nx = self.zero_next
        elif next_state is None:
            raise ValueError("next_state is None for a step that is not done")
        else:
            nx = self._x(next_state)
        self.transitions.add(x, a, r, nx, float(bool(done)))
        self.steps += 1
        p = self.params
        if self.steps % p.train_every == 0 and len(self.transitions) >= max(p.learning_starts, 1):
            self.train_step()

    def learn_target(
        self,
        state: Any,
        action: int,
        target: float,
        *,
        experience: bool = True,
        ga: bool = False,
        weight: float = 1.0,
    ) -> None:
        """Queue (state, action) -> ``target`` for the bootstrap loss of the next gradient
        steps (Algorithm 1, line 11). ``experience`` and ``ga`` are ignored; ``weight`` must
        be 1 (the loss is weighted by ``DQNParams.bootstrap_weight``)."""
        self._unweighted(weight)
        x, a = self._check(state, action)
        self.bootstrap.add(x, a, finite(target, "target") / self.params.value_scale)

    def learn_targets(
        self,
        state: Any,
        targets: Any,
        mask: Any,
        *,
        experience: bool = True,
        ga: bool = False,
        weight: float = 1.0,
    ) -> None:
        """``learn_target`` for every action ``a`` with ``mask[a]``, in one call (the same rows,
        in the same order, as the loop)."""
        self._unweighted(weight)
        x = self._x(state)
        targets, mask = np.asarray(targets, dtype=float), np.asarray(mask, dtype=bool)
        if targets.shape != (self.n_actions,) or mask.shape != (self.n_actions,):
            raise ValueError(
                f"targets {targets.shape} and mask {mask.shape}: expected ({self.n_actions},)"
            )
        scale = self.params.value_scale
        actions = np.flatnonzero(mask)
        values = targets[actions]
        if not np.isfinite(values).all():  # the loop adds the rows before the first bad one
            for a in actions:
                self.bootstrap.add(x, int(a), finite(targets[a], "target") / scale)
            return
        # the loop's rows in one write (float64 / scale, as the loop's Python floats)
        self.bootstrap.add_rows(np.broadcast_to(x, (len(actions), x.size)), actions, values / scale)

    def train_step(self) -> float:
        """One gradient step (TD loss + weighted bootstrap loss); returns the loss."""
        p = self.params
        self.transitions.flush()
        losses = []
        n = self.transitions.stored()
        if n:
            b = self.transitions.sample(min(p.batch_size, n))
            with torch.no_grad():
                next_q = forward(self._target_layers, b["next_state"])
                if p.double:
                    best = forward(self._layers, b["next_state"]).argmax(1, keepdim=True)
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
        if self.updates % p.target_every == 0:  # target_net.load_state_dict(net.state_dict())
            copy_parameters(self._target_params, self._params)
        return float(loss.detach())

    # -- persistence ------------------------------------------------------------------------
    def _extra_state(self) -> dict[str, Any]:
        return {
            "target_net": self.target_net.state_dict(),
            "transitions": self.transitions.state_dict(),
            "bootstrap": self.bootstrap.state_dict(),
            "steps": self.steps,
        }

    def _load_extra(self, data: dict[str, Any], path: Path) -> None:
        check_network(data["target_net"], "target_net")
        load_state(self.target_net, data["target_net"], path, "target network")
        self._restore_memory(self.transitions, data["transitions"], "transitions")
        self._restore_memory(self.bootstrap, data["bootstrap"], "bootstrap")
        self.steps = count(data["steps"], "steps")


def build(params: dict[str, Any], n_inputs: int, n_actions: int, seed: int) -> DQN:
    """The ``model = "dqn"`` builder of ``experiments.run.build``: params are DQNParams fields."""
    return DQN(n_inputs, n_actions, DQNParams.from_dict(params), seed=seed)


__all__ = ["DQN", "DQNParams", "build"]
