"""A learned categorical Contingency Model: an MLP over the task-state bits with a softmax over a
vocabulary of teaching signals, trained online on the observed (task state, signal) pairs; it
implements ``sgxcs.protocols.Contingency`` like the count-based ``sgxcs.contingency``.

- Vocabulary: each distinct signal gets the next output of the softmax the first time it is
  observed (at most ``vocabulary`` signals; one more is refused with a ValueError). Outputs not
  yet assigned are masked out of the softmax.
- Training: ``observe`` adds the pair to a replay memory (``neural._memory``); every ``train_every``
  observations one Adam step of cross-entropy on the pairs observed since the last step plus a
  random batch of ``batch_size`` older ones.
- ``social_state(s)`` is the most probable signal, or None when ``s`` is unlike anything seen:
  **None when the Hamming distance from ``s`` to the nearest task state observed so far exceeds
  ``max_distance``** (default 2: on the button task's one-hot encoding, states that differ in
  one feature, colour, shape or gaze, are at distance 2, so the model answers for a state that
  shares all but one feature with an observed one, and is silent farther away), **or when the
  most probable signal has a probability below ``min_probability``** (default 0: no threshold).
  Before the first observation it answers None for every state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from sgxcs.checks import count, is_real, shown
from sgxcs.contingency import state_key
from sgxcs.protocols import Contingency

from ._memory import Memory
from ._torch import (
    MAX_ROWS,
    MAX_WIDTH,
    BitInputs,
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
    forward,
    linear_layers,
    load_file,
    load_state,
    loaded,
    mlp,
    n_parameters,
    params_from_dict,
    plain_adam,
    save_file,
)

FORMAT = "sgxcs.learned_contingency"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class LearnedContingencyParams:
    """Every parameter of the learned contingency, with the defaults the configs use."""

    hidden: tuple[int, ...] = (32,)  # widths of the hidden ReLU layers
    lr: float = 1e-2  # Adam learning rate
    vocabulary: int = 128  # most distinct signals (outputs of the softmax)
    batch_size: int = 32  # older pairs replayed per gradient step
    buffer_size: int = 5_000  # pairs kept (first in, first out)
    train_every: int = 1  # observations between gradient steps
    max_distance: int = 2  # farther (Hamming) from every observed task state: None
    min_probability: float = 0.0  # most probable signal less likely than this: None

    def __post_init__(self) -> None:
        check_hidden("hidden", self.hidden)
        check_float("lr", self.lr, 0.0, 10.0, open_low=True)
        check_int("vocabulary", self.vocabulary, 1, MAX_WIDTH)
        check_int("batch_size", self.batch_size, 1)
        check_int("buffer_size", self.buffer_size, 1, MAX_ROWS)
        check_int("train_every", self.train_every, 1)
        check_int("max_distance", self.max_distance, 0)
        check_float("min_probability", self.min_probability, 0.0, 1.0)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> LearnedContingencyParams:
        return params_from_dict(cls, values, "learned contingency")


_PAIR = {"state": np.float32, "signal": np.int64}


class LearnedContingency(Contingency):
    """P(signal | task state) by an MLP (see the module docstring)."""

    save_suffix = ".pt"

    def __init__(
        self,
        n_inputs: int,
        params: LearnedContingencyParams | None = None,
        seed: int | None = None,
    ):
        check_int("n_inputs", n_inputs, 1)
        self.n_inputs = int(n_inputs)
        self.params = params if params is not None else LearnedContingencyParams()
        self.seed = seed
        init_seed, sample_seed = child_seeds(seed, 2)
        p = self.params
        self.net = mlp(self.n_inputs, p.hidden, p.vocabulary, init_seed)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=p.lr)
        self._layers = linear_layers(self.net)  # the lean forward pass (neural._qnet)
        self._params = list(self.net.parameters())
        self._size = n_parameters(self.net)
        self._inputs = BitInputs(self.n_inputs, "task state")
        self.memory = Memory(p.buffer_size, torch.Generator().manual_seed(sample_seed), _PAIR)
        self._ids: dict[Any, int] = {}  # signal key -> softmax output
        self._signals: list[Any] = []  # softmax output -> the signal as first observed
        self._seen: dict[bytes, int] = {}  # observed task state -> row of _seen_bits
        self._seen_bits = np.zeros((0, self.n_inputs), dtype=np.int8)
        self.observations = 0
        self.updates = 0

    # -- the Contingency protocol -----------------------------------------------------------
    def observe(self, task_state: Any, signal: Hashable) -> None:
        """Record one (task state, signal) pair (Algorithm 1, line 4) and train on schedule."""
        if signal is None:
            raise ValueError("signal is None: only given signals are observed")
        x = self._inputs(task_state)[0]
        key = state_key(signal)
        i = self._ids.get(key)
        if i is None:
            if len(self._signals) >= self.params.vocabulary:
                raise ValueError(
                    f"signal {signal!r} would be distinct signal number {len(self._signals) + 1}"
                    f"; this contingency holds at most vocabulary={self.params.vocabulary}"
                )
            i = self._ids[key] = len(self._signals)
            self._signals.append(signal)
        sk = x.astype(np.int8).tobytes()
        if sk not in self._seen:
            self._seen[sk] = len(self._seen)
            self._seen_bits = np.vstack([self._seen_bits, x.astype(np.int8)])
        self.memory.add(x, i)
        self.observations += 1
        if self.observations % self.params.train_every == 0:
            self.train_step()

    def distance(self, task_state: Any) -> int | None:
        """Hamming distance to the nearest observed task state (None before any)."""
        x = self._inputs(task_state)[0].astype(np.int8)
        if x.tobytes() in self._seen:
            return 0
        if not self._seen:
            return None
        return int((self._seen_bits != x).sum(axis=1).min())

    def probabilities(self, task_state: Any) -> list[tuple[Any, float]]:
        """(signal, probability) for every signal observed so far, in the order they were first
        seen (empty before any). A list, not a dict: bit-vector signals are not hashable."""
        if not self._signals:
            return []
        p = self._probs(self._inputs(task_state)[1])
        return [(s, float(v)) for s, v in zip(self._signals, p)]

    def social_state(self, task_state: Any) -> Any | None:
        """The most probable signal, or None by the rule of the module docstring."""
        d = self.distance(task_state)
        if d is None or d > self.params.max_distance:
            return None
        p = self._probs(self._inputs(task_state)[1])
        best = int(np.argmax(p))
        if p[best] < self.params.min_probability:
            return None
        return self._signals[best]

    def knows(self, task_state: Any) -> bool:
        """Would ``social_state`` answer for this task state?"""
        return self.social_state(task_state) is not None

    def __len__(self) -> int:
        """Number of distinct task states observed."""
        return len(self._seen)

    def size(self) -> int:
        """Number of parameters of the network."""
        return self._size

    # -- training ---------------------------------------------------------------------------
    def _logits(self, x: torch.Tensor) -> torch.Tensor:
        return forward(self._layers, x)[..., : len(self._signals)]

    def _probs(self, x: torch.Tensor) -> np.ndarray:
        with torch.no_grad():
            return torch.softmax(self._logits(x), -1).numpy()

    def train_step(self) -> float:
        """One cross-entropy step on the new pairs and a random batch of older ones."""
        b = self.memory.fresh_and_replay(self.params.batch_size)
        if b is None:
            return 0.0
        loss = F.cross_entropy(self._logits(b["state"]), b["signal"])
        clear_grads(self._params)  # optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if plain_adam(self.optimizer):  # optimizer.step(), bit for bit (neural._qnet)
            adam_step(self.optimizer)
        else:
            self.optimizer.step()
        self.updates += 1
        return float(loss.detach())

    # -- persistence ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly snapshot for reading (not for loading: ``save`` / ``load`` are the
        model's file): the vocabulary, and every observed task state with the signal the model
        gives it and that signal's probability. Bit vectors are lists of ints."""

        def out(v: Any) -> Any:
            return np.asarray(v).astype(int).tolist() if isinstance(v, np.ndarray) else v

        answers = []
        for row in self._seen_bits:
            probs = self._probs(torch.from_numpy(row.astype(np.float32)))
            best = int(np.argmax(probs))
            answers.append([row.astype(int).tolist(), out(self._signals[best]), float(probs[best])])
        return {
            "format": FORMAT + ".snapshot",
            "observations": self.observations,
            "signals": [out(s) for s in self._signals],
            "answers": answers,
        }

    def save(self, path: str | Path) -> None:
        """Parameters, network, optimizer, replay memory, vocabulary and observed states.

        Signals are saved as data: bit vectors as int8 tensors, tuples, strings and numbers as
        they are (anything else is refused)."""
        save_file(
            path,
            {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "n_inputs": self.n_inputs,
                "params": dataclasses.asdict(self.params),
                "net": self.net.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "memory": self.memory.state_dict(),
                "signals": [_pack_signal(s) for s in self._signals],
                "seen": torch.from_numpy(self._seen_bits.copy()),
                "observations": self.observations,
                "updates": self.updates,
            },
        )

    def load(self, path: str | Path) -> None:
        """Replace this model's state with the one saved at ``path``; refuses another kind of
        file, one saved for another task-state size, or any field out of range (NaN or huge
        weights, signals that are not data, repeated or more than ``vocabulary``, observed
        states that are not bits, replay rows naming no signal, counters), naming the file and
        the field; a refused load changes nothing."""
        path = Path(path)
        data = load_file(path, FORMAT, FORMAT_VERSION, {"n_inputs": self.n_inputs})
        fresh = loaded(path, f"{FORMAT} file", lambda: self._restored(data, path))
        self.__dict__.update(fresh.__dict__)

    def _restored(self, data: dict[str, Any], path: Path) -> LearnedContingency:
        """A new model holding every saved field of ``data``, each checked first."""
        params = LearnedContingencyParams.from_dict(data["params"])
        fresh = LearnedContingency(self.n_inputs, params, seed=self.seed)
        check_network(data["net"], "net")
        load_state(fresh.net, data["net"], path, "network")
        check_optimizer(data["optimizer"], fresh.optimizer, "optimizer")
        load_state(fresh.optimizer, data["optimizer"], path, "optimizer state")
        fresh._restore_signals(data["signals"])
        fresh._restore_seen(data["seen"])
        shapes = {"state": (self.n_inputs,), "signal": ()}
        fresh.memory.check_state(data["memory"], shapes, "memory")
        fresh.memory.load_state_dict(data["memory"])
        rows = fresh.memory.rows()
        if rows is not None:
            check_bits(rows["state"], self.n_inputs, "memory state")
            check_range(rows["signal"], 0, len(fresh._signals) - 1, "memory signal")
        fresh.observations = count(data["observations"], "observations")
        fresh.updates = count(data["updates"], "updates")
        return fresh

    def _restore_signals(self, packed: Any) -> None:
        """The saved vocabulary: at most ``vocabulary`` distinct signals, each data."""
        vocabulary = self.params.vocabulary
        if not isinstance(packed, list) or len(packed) > vocabulary:
            raise ValueError(f"signals: expected a list of at most vocabulary={vocabulary}")
        for k, item in enumerate(packed):
            signal = _unpack_signal(item, f"signals[{k}]")
            key = state_key(signal)
            if key in self._ids:
                raise ValueError(f"signals[{k}] {shown(signal)}: repeats an earlier signal")
            self._ids[key] = len(self._signals)
            self._signals.append(signal)

    def _restore_seen(self, seen: Any) -> None:
        """The saved observed task states: distinct rows of bits."""
        if not isinstance(seen, torch.Tensor) or seen.dtype != torch.int8:
            raise ValueError(f"seen {shown(seen)}: expected an int8 tensor of observed states")
        rows = seen.numpy().reshape(-1, self.n_inputs)
        check_bits(torch.from_numpy(rows), self.n_inputs, "seen")
        self._seen = {row.tobytes(): k for k, row in enumerate(rows)}
        if len(self._seen) != len(rows):
            raise ValueError("seen: a task state repeats")
        self._seen_bits = rows.copy()


def _pack_signal(signal: Any) -> Any:
    if isinstance(signal, np.ndarray):
        return {"bits": torch.from_numpy(signal.astype(np.int8))}
    if isinstance(signal, tuple):
        return {"tuple": list(signal)}
    if isinstance(signal, (str, int, float, bool)):
        return {"value": signal}
    raise ValueError(
        f"signal {signal!r} cannot be saved: expected a bit vector, a tuple, a string or a number"
    )


def _plain(value: Any) -> bool:
    """A signal's scalar as saved: a string, a bool, an int or a finite float."""
    return isinstance(value, str | bool) or is_real(value)


def _unpack_signal(packed: Any, what: str) -> Any:
    """A saved signal (``_pack_signal``'s form), refused naming ``what`` unless it is data."""
    if isinstance(packed, dict) and len(packed) == 1:
        ((kind, v),) = packed.items()
        if kind == "bits" and isinstance(v, torch.Tensor) and v.dtype == torch.int8:
            if v.ndim == 1 and bool(((v == 0) | (v == 1)).all()):
                return v.numpy().astype(np.int8)
        if kind == "tuple" and isinstance(v, list) and all(_plain(x) for x in v):
            return tuple(v)
        if kind == "value" and _plain(v):
            return v
    raise ValueError(
        f"{what} {shown(packed)}: expected {{'bits': int8 bits}}, {{'tuple': [...]}} or "
        "{'value': a string or number}"
    )


def build(
    params: dict[str, Any], n_inputs: int, n_signal_bits: int, seed: int
) -> LearnedContingency:
    """The ``contingency.model = "learned"`` builder of ``experiments.run.build``: params are
    ``LearnedContingencyParams`` fields (``n_signal_bits`` is not needed: the vocabulary is
    built from the signals observed)."""
    return LearnedContingency(n_inputs, LearnedContingencyParams.from_dict(params), seed=seed)


__all__ = ["LearnedContingency", "LearnedContingencyParams", "build"]
