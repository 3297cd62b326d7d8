"""A social model MLP: teaching signal bits -> one predicted value per action, behind the
``sgxcs.protocols.Model`` interface, so that it swaps in for the XCS Social Model of Algorithm 1.

What it predicts depends on the agent's ``social_mode`` (``sgxcs.agent.AgentConfig``), not on the
model: in ``reward`` mode (the paper) the agent calls ``learn(signal, a, r, None, True)`` and the
network learns the immediate task reward of each (signal, action); in ``qvalue`` mode (section 5.3
and 6 of the paper) the agent calls ``learn_target(signal, a, r + gamma * max_a' Q_S(s'_S, a'))``
on steps that do not end the problem, and the network learns state-action values.

Every call adds one (signal, action, target) sample to a replay memory (``neural._memory``;
first in, first out, ``buffer_size``); every ``train_every`` samples one Adam step on the samples
added since the last step plus a random batch of ``batch_size`` older ones (a squared error on
values scaled by ``value_scale``). ``learn`` with ``done=False`` uses
``r + gamma * max_a' Q(next)`` from the network itself. ``predict``: ``confident`` is the system
prediction (see ``neural._qnet``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch.nn.functional as F

from sgxcs.checks import count
from sgxcs.protocols import td_target

from ._memory import Memory
from ._qnet import ValueNetwork, check_common
from ._torch import finite, params_from_dict


@dataclass(frozen=True)
class SocialMLPParams:
    """Every social-MLP hyperparameter; the defaults are the ones the button-task configs use."""

    hidden: tuple[int, ...] = (32,)  # widths of the hidden ReLU layers
    lr: float = 1e-3  # Adam learning rate
    gamma: float = 0.7  # discount of learn(..., done=False) only (the agent's gamma otherwise)
    batch_size: int = 32  # older samples replayed per gradient step
    buffer_size: int = 2_000  # samples kept (first in, first out)
    train_every: int = 2  # samples between gradient steps
    value_scale: float = 1000.0  # the network learns value / value_scale
    epsilon: float = 1.0  # act(explore=True): probability of a uniformly random action
    epsilon_final: float | None = None
    epsilon_decay_steps: int = 0
    grad_clip: float = 10.0  # max gradient norm (0: no clipping)

    def __post_init__(self) -> None:
        check_common(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SocialMLPParams:
        return params_from_dict(cls, values, "social MLP")


_SAMPLE = {"state": np.float32, "action": np.int64, "target": np.float32}


class SocialMLP(ValueNetwork):
    """Signal bits -> value per action (see the module docstring)."""

    FORMAT = "sgxcs.social_mlp"

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        params: SocialMLPParams | None = None,
        seed: int | None = None,
    ):
        params = params if params is not None else SocialMLPParams()
        super().__init__(n_inputs, n_actions, params, seed)

    def _build(self, seed: int | None) -> None:
        super()._build(seed)
        self.memory = Memory(self.params.buffer_size, self._generator(0), _SAMPLE)
        self.samples = 0  # samples added so far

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
        """One sample with target ``reward`` (``done``) or ``reward + gamma * max Q(next)``."""
        target = td_target(
            finite(reward, "reward"), done, next_state, self.params.gamma,
            lambda nx: float(self._values(self._t(nx)).max()),
        )  # fmt: skip
        self.learn_target(state, action, target)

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
        """One sample (state, action) -> ``target``. ``experience`` and ``ga`` are ignored;
        ``weight`` must be 1."""
        self._unweighted(weight)
        x, a = self._check(state, action)
        self.memory.add(x, a, finite(target, "target") / self.params.value_scale)
        self.samples += 1
        if self.samples % self.params.train_every == 0:
            self.train_step()

    def train_step(self) -> float:
        """One gradient step on the new samples and a random batch of older ones."""
        b = self.memory.fresh_and_replay(self.params.batch_size)
        if b is None:
            return 0.0
        loss = F.mse_loss(self._q(b["state"], b["action"]), b["target"])
        self._step(loss)
        return float(loss.detach())

    def _extra_state(self) -> dict[str, Any]:
        return {"memory": self.memory.state_dict(), "samples": self.samples}

    def _load_extra(self, data: dict[str, Any], path: Path) -> None:
        self._restore_memory(self.memory, data["memory"], "memory")
        self.samples = count(data["samples"], "samples")


def build(params: dict[str, Any], n_inputs: int, n_actions: int, seed: int) -> SocialMLP:
    """The ``model = "mlp"`` builder of ``experiments.run.build``: params are ``SocialMLPParams``
    fields."""
    return SocialMLP(n_inputs, n_actions, SocialMLPParams.from_dict(params), seed=seed)


__all__ = ["SocialMLP", "SocialMLPParams", "build"]
