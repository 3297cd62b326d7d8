"""The part the DQN task model and the social MLP share: an MLP of per-action values behind the
``sgxcs.protocols.Model`` interface (predict / act / size / save / load), with its own seeds.

Values are learned on a scale of ``value_scale`` (the network outputs ``Q / value_scale``; the
button task's rewards are ±1000), and reported in reward units.

The "confident" prediction of a single network is its system prediction: a network has no
per-rule fitness to pick a most reliable estimate by, so ``Prediction.confident`` is the same
array as ``Prediction.system``, and every action is supported (a network answers for every
state and action).

A step's cost is torch's per-call overhead on tiny tensors, not arithmetic, so the hot path calls
what ``nn.Module`` and the optimizer's helpers would call, without their machinery: the forward
pass is ``_torch.forward`` on the network's own parameters, a state is checked and converted once
(``_torch.BitInputs``), gradients are cleared and clipped by ``_torch.clear_grads`` and
``_torch.clip_grad_norm`` (the operations of ``zero_grad(set_to_none=True)`` and
``clip_grad_norm_``, in their order), and Adam steps by ``_torch.adam_step`` (torch's foreach
form of the same step). Results are bit for bit those of ``net(x)``, ``zero_grad``,
``clip_grad_norm_`` and ``optimizer.step()``.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sgxcs.checks import VALUE_LIMIT, count, generator_from_state
from sgxcs.protocols import Model, Prediction

from ._torch import (
    MAX_ROWS,
    BitInputs,
    action_index,
    adam_step,
    check_bits,
    check_float,
    check_hidden,
    check_int,
    check_network,
    check_optimizer,
    check_range,
    child_seeds,
    clear_grads,
    clip_grad_norm,
    forward,
    linear_layers,
    load_file,
    load_state,
    loaded,
    mlp,
    n_parameters,
    plain_adam,
    rng_state,
    save_file,
)


def check_common(p: Any) -> None:
    """Checks of the parameters every value network has."""
    check_hidden("hidden", p.hidden)
    check_float("lr", p.lr, 0.0, 10.0, open_low=True)
    check_float("gamma", p.gamma, 0.0, 1.0)
    check_int("batch_size", p.batch_size, 1)
    check_int("buffer_size", p.buffer_size, 1, MAX_ROWS)
    check_int("train_every", p.train_every, 1)
    check_float("value_scale", p.value_scale, 0.0, VALUE_LIMIT, open_low=True)
    check_float("epsilon", p.epsilon, 0.0, 1.0)
    if p.epsilon_final is not None:
        check_float("epsilon_final", p.epsilon_final, 0.0, 1.0)
    check_int("epsilon_decay_steps", p.epsilon_decay_steps, 0)
    check_float("grad_clip", p.grad_clip, 0.0, float("inf"))


class ValueNetwork(Model):
    """An MLP ``n_inputs`` bits -> ``n_actions`` values, with its optimizer and generators."""

    FORMAT = "sgxcs.neural"
    FORMAT_VERSION = 1
    #: file suffix for ``experiments.run.execute.save_models`` (``save`` writes torch, not JSON)
    save_suffix = ".pt"

    def __init__(self, n_inputs: int, n_actions: int, params: Any, seed: int | None = None):
        check_int("n_inputs", n_inputs, 1)
        check_int("n_actions", n_actions, 1)
        self.n_inputs = int(n_inputs)
        self.n_actions = int(n_actions)
        self.params = params
        self.seed = seed
        self._build(seed)

    # -- construction -----------------------------------------------------------------------
    def _build(self, seed: int | None) -> None:
        """Network, optimizer and generators from ``seed``: the initial weights, the
        exploration draws and each replay memory's sampling have independent seeds."""
        init_seed, explore_seed, *self._memory_seeds = child_seeds(seed, 4)
        p = self.params
        self.net = mlp(self.n_inputs, p.hidden, self.n_actions, init_seed)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=p.lr)
        self._layers = linear_layers(self.net)  # what forward() runs on: net's own tensors
        self._params = list(self.net.parameters())  # the optimizer's, in its order
        self._size = n_parameters(self.net)
        self._inputs = BitInputs(self.n_inputs)
        self.rng = np.random.default_rng(explore_seed)
        self.updates = 0  # gradient steps so far
        self.explore_steps = 0  # act(..., explore=True) calls so far

    def _generator(self, k: int) -> torch.Generator:
        """The sampling generator of replay memory ``k`` (0 or 1)."""
        return torch.Generator().manual_seed(self._memory_seeds[k])

    # -- inputs -----------------------------------------------------------------------------
    def _x(self, state: Any) -> np.ndarray:
        """``state`` checked as ``n_inputs`` bits, as float32 (shared: not to be changed)."""
        return self._inputs(state)[0]

    def _t(self, state: Any) -> torch.Tensor:
        """``_x(state)`` as a tensor (the same memory)."""
        return self._inputs(state)[1]

    def _values(self, x: torch.Tensor) -> np.ndarray:
        with torch.no_grad():
            out = forward(self._layers, x)
        return out.numpy().astype(np.float64) * self.params.value_scale

    # -- the Model protocol -----------------------------------------------------------------
    def predict(self, state: Any) -> Prediction:
        """The network's values of every action in ``state`` (reward units); ``confident`` is
        the same array (see the module docstring) and every action is supported."""
        values = self._values(self._t(state))
        return Prediction(values, values.copy(), np.ones(self.n_actions, dtype=bool))

    def epsilon(self) -> float:
        """Probability of a uniformly random action on an explore step, now."""
        p = self.params
        if p.epsilon_final is None or p.epsilon_decay_steps == 0:
            return p.epsilon
        frac = min(self.explore_steps / p.epsilon_decay_steps, 1.0)
        return p.epsilon + frac * (p.epsilon_final - p.epsilon)

    def act(self, state: Any, explore: bool) -> int:
        """Exploring: a uniformly random action with probability ``epsilon()`` (1.0 by default:
        the agent's explore policy, as XCS explores), else greedy. Not exploring: an action of
        highest value, ties broken at random."""
        x = self._t(state)  # checked even when the action is random
        if explore:
            eps = self.epsilon()
            self.explore_steps += 1
            if eps >= 1.0 or self.rng.random() < eps:
                return int(self.rng.integers(self.n_actions))
        values = self._values(x)
        best = np.flatnonzero(values == values.max())
        return int(best[0] if best.size == 1 else self.rng.choice(best))

    def size(self) -> int:
        """Number of parameters of the network (a target network, where there is one, is a copy
        and not counted)."""
        return self._size

    # -- training ---------------------------------------------------------------------------
    def _step(self, loss: torch.Tensor) -> None:
        """zero_grad(set_to_none=True), backward, clip_grad_norm_, Adam (module docstring)."""
        clear_grads(self._params)
        loss.backward()
        if self.params.grad_clip > 0:
            clip_grad_norm(self._params, self.params.grad_clip)
        if plain_adam(self.optimizer):
            adam_step(self.optimizer)
        else:  # not built here: torch's own step
            self.optimizer.step()
        self.updates += 1

    def _q(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """The online network's value of action ``a[i]`` in state ``x[i]``, for each row."""
        return forward(self._layers, x).gather(1, a.long().unsqueeze(1)).squeeze(1)

    def _check(self, state: Any, action: Any) -> tuple[np.ndarray, int]:
        return self._x(state), action_index(action, self.n_actions)

    def _unweighted(self, weight: float) -> None:
        """A network's bootstrap is a loss term, not a rate (``weights_targets`` is False):
        any ``weight`` but 1 is refused, naming the option that weighs it instead."""
        if weight != 1.0:
            raise ValueError(
                f"weight={weight!r}: {type(self).__name__} weighs no single update (agent "
                "bootstrap_weight must be 1; a DQN weighs its bootstrap loss by its own "
                "bootstrap_weight)"
            )

    # -- persistence ------------------------------------------------------------------------
    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra(self, data: dict[str, Any], path: Path) -> None:
        pass

    def save(self, path: str | Path) -> None:
        """Everything needed to continue exactly: parameters, network, optimizer, replay
        memories, counters and random states (``torch.save`` of state dicts, atomically)."""
        save_file(
            path,
            {
                "format": self.FORMAT,
                "format_version": self.FORMAT_VERSION,
                "n_inputs": self.n_inputs,
                "n_actions": self.n_actions,
                "params": asdict(self.params),
                "net": self.net.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "rng": rng_state(self.rng),
                "updates": self.updates,
                "explore_steps": self.explore_steps,
                **self._extra_state(),
            },
        )

    def load(self, path: str | Path) -> None:
        """Replace this model's state (parameters included) with the one saved at ``path``;
        refuses another kind of file, one saved for other input or action sizes, or any field
        out of range (NaN or huge weights, a malformed generator state, counters, replay rows),
        naming the file and the field; a refused load changes nothing."""
        path = Path(path)
        data = load_file(
            path, self.FORMAT, self.FORMAT_VERSION,
            {"n_inputs": self.n_inputs, "n_actions": self.n_actions},
        )  # fmt: skip
        try:
            params = type(self.params).from_dict(data["params"])
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{path}: bad parameters ({e})") from e
        fresh = type(self)(self.n_inputs, self.n_actions, params, seed=self.seed)
        loaded(path, f"{self.FORMAT} file", lambda: fresh._restore(data, path))
        self.__dict__.update(fresh.__dict__)  # only once everything loaded

    def _restore(self, data: dict[str, Any], path: Path) -> None:
        """Every saved field into this fresh model, each checked first (see ``load``)."""
        check_network(data["net"], "net")
        load_state(self.net, data["net"], path, "network")
        check_optimizer(data["optimizer"], self.optimizer, "optimizer")
        load_state(self.optimizer, data["optimizer"], path, "optimizer state")
        self.rng = generator_from_state(data["rng"], "rng")
        self.updates = count(data["updates"], "updates")
        self.explore_steps = count(data["explore_steps"], "explore_steps")
        self._load_extra(data, path)

    def _restore_memory(self, memory: Any, saved: Any, what: str) -> None:
        """A saved replay memory into ``memory``: its layout checked (``Memory.check_state``),
        then its rows: states of bits, actions in range, done flags 0/1, rewards and targets
        finite and within VALUE_LIMIT."""
        shapes = {k: (self.n_inputs,) if k.endswith("state") else () for k in memory.dtypes}
        memory.check_state(saved, shapes, what)
        memory.load_state_dict(saved)
        rows = memory.rows()
        if rows is None:
            return
        for key in memory.dtypes:
            where = f"{what} {key}"
            if key.endswith("state"):
                check_bits(rows[key], self.n_inputs, where)
            elif key == "action":
                check_range(rows[key], 0, self.n_actions - 1, where)
            elif key == "done":
                check_bits(rows[key].unsqueeze(1), 1, where)
            else:
                check_range(rows[key], -VALUE_LIMIT, VALUE_LIMIT, where)
