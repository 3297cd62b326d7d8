"""Tabular Q-learning behind the ``sgxcs.protocols.Model`` interface: the baseline a user would
try first on a task as small as the button task (25 reachable task states, 6 actions).

One row of Q-values per distinct state (a bit vector, used as a key), created on the first update
of that state; a state without a row is valued ``q_init`` for every action. Updates are
``Q(s, a) += alpha * (target - Q(s, a))`` with target ``r`` at the end of a problem, else
``r + gamma * max_a' Q(s', a')`` (``learn``), or the given target (``learn_target``, the social
bootstrap of Algorithm 1; ``experience`` and ``ga`` are accepted and ignored).

``predict`` gives the row as both the system and the confident prediction (one estimate per
action, nothing to choose between) and supports every action (the table values every action of
every state, ``q_init`` until learned). ``act`` explores as XCS does (a uniformly random action
with probability ``epsilon``, 1.0 by default) and is greedy otherwise, ties broken at random.
``size()`` is the number of table entries (rows x actions). numpy only.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .checks import (
    REWARD_LIMIT,
    VALUE_LIMIT,
    bounded_reward,
    count,
    finite,
    generator_from_state,
    is_real,
    known_fields,
    shown,
)
from .files import write_text_atomic
from .protocols import Model, Prediction, td_target

FORMAT = "sgxcs.qtable"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class QTableParams:
    """Tabular Q-learning parameters (the defaults follow Table 1: beta 0.2, gamma 0.7)."""

    alpha: float = 0.2  # learning rate
    gamma: float = 0.7  # discount
    q_init: float = 0.0  # value of an action never updated
    epsilon: float = 1.0  # explore steps: probability of a uniformly random action

    def __post_init__(self) -> None:
        for key, low, high in (("alpha", 0.0, 1.0), ("gamma", 0.0, 1.0), ("epsilon", 0.0, 1.0)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not low <= v <= high:
                raise ValueError(f"{key}={v!r}: expected a number in [{low}, {high}]")
        if self.alpha == 0:
            raise ValueError("alpha=0: expected a learning rate in (0, 1]")
        v = self.q_init
        if not is_real(v):
            raise ValueError(f"q_init={shown(v)}: expected a finite number")
        if abs(v) > REWARD_LIMIT:  # a value in reward units, bounded as rewards are
            raise ValueError(f"q_init={v!r}: expected a magnitude at most {REWARD_LIMIT:g}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> QTableParams:
        known_fields(cls, values, "Q-table parameter")
        return cls(**dict(values))


class QTable(Model):
    """A Q-table over ``n_inputs``-bit states and ``n_actions`` actions."""

    weights_targets = True  # learn_target scales alpha by ``weight``
    save_suffix = ".json"  # ``save`` writes ``to_dict`` as JSON

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        params: QTableParams | None = None,
        seed: int | None = None,
    ):
        for key, v in (("n_inputs", n_inputs), ("n_actions", n_actions)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{key}={v!r}: expected a positive integer")
        self.n_inputs = int(n_inputs)
        self.n_actions = int(n_actions)
        self.params = params if params is not None else QTableParams()
        self.rng = np.random.default_rng(seed)
        self._rows: dict[bytes, int] = {}
        self._q = np.empty((16, self.n_actions))
        self.updates = 0

    # -- inputs -----------------------------------------------------------------------------
    def _key(self, state: Any) -> bytes:
        x = np.asarray(state)
        if x.shape != (self.n_inputs,):
            raise ValueError(
                f"state of shape {x.shape}; expected a bit vector of shape ({self.n_inputs},)"
            )
        if x.dtype != np.int8:
            if x.dtype.kind not in "biuf":
                raise ValueError(f"state {state!r} of dtype {x.dtype}; expected bits 0/1")
            x8 = x.astype(np.int8)
            if not np.array_equal(x8, x):
                raise ValueError(f"state {x.tolist()} is not made of bits 0/1")
            x = x8
        if not ((x == 0) | (x == 1)).all():
            raise ValueError(f"state {x.tolist()} has values other than 0 and 1")
        return x.tobytes()

    def _action(self, action: Any) -> int:
        a = int(action)
        if a != action or not 0 <= a < self.n_actions:
            raise ValueError(f"action {action!r} out of range; expected 0..{self.n_actions - 1}")
        return a

    def _values(self, key: bytes) -> np.ndarray:
        i = self._rows.get(key)
        if i is None:
            return np.full(self.n_actions, float(self.params.q_init))
        return self._q[i].copy()

    def _row(self, key: bytes) -> int:
        i = self._rows.get(key)
        if i is None:
            i = len(self._rows)
            if i == self._q.shape[0]:
                self._q = np.concatenate([self._q, np.empty_like(self._q)])
            self._q[i] = self.params.q_init
            self._rows[key] = i
        return i

    # -- the Model protocol -----------------------------------------------------------------
    def predict(self, state: Any) -> Prediction:
        values = self._values(self._key(state))
        return Prediction(values, values.copy(), np.ones(self.n_actions, dtype=bool))

    def act(self, state: Any, explore: bool) -> int:
        values = self._values(self._key(state))
        if explore and (self.params.epsilon >= 1.0 or self.rng.random() < self.params.epsilon):
            return int(self.rng.integers(self.n_actions))
        best = np.flatnonzero(values == values.max())
        return int(best[0] if best.size == 1 else self.rng.choice(best))

    def _update(self, key: bytes, action: int, target: float, weight: float = 1.0) -> None:
        i = self._row(key)
        self._q[i, action] += weight * self.params.alpha * (target - self._q[i, action])
        self.updates += 1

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
        key, a, r = self._key(state), self._action(action), bounded_reward(reward)
        target = td_target(
            r, done, next_state, self.params.gamma,
            lambda nx: float(self._values(self._key(nx)).max()),
        )  # fmt: skip
        self._update(key, a, target)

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
        """Move Q(state, action) toward ``target`` at rate ``weight`` x alpha; ``experience``
        and ``ga`` are ignored."""
        self._update(self._key(state), self._action(action), finite(target, "target"),
                     _weight(weight))  # fmt: skip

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
        """``learn_target`` for every action ``a`` with ``mask[a]``, in one call."""
        w = _weight(weight)
        key = self._key(state)
        targets, mask = np.asarray(targets, dtype=float), np.asarray(mask, dtype=bool)
        if targets.shape != (self.n_actions,) or mask.shape != (self.n_actions,):
            raise ValueError(
                f"targets {targets.shape} and mask {mask.shape}: expected ({self.n_actions},)"
            )
        for a in np.flatnonzero(mask):
            self._update(key, int(a), finite(targets[a], "target"), w)

    def size(self) -> int:
        """Number of table entries: states with a row x actions."""
        return len(self._rows) * self.n_actions

    def __len__(self) -> int:
        """Number of states with a row."""
        return len(self._rows)

    # -- persistence ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        keys = sorted(self._rows, key=self._rows.__getitem__)
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "n_inputs": self.n_inputs,
            "n_actions": self.n_actions,
            "params": dataclasses.asdict(self.params),
            "updates": self.updates,
            "rng": self.rng.bit_generator.state,
            "states": [np.frombuffer(k, dtype=np.int8).tolist() for k in keys],
            "q": [self._q[self._rows[k]].tolist() for k in keys],
        }

    def save(self, path: str | Path) -> None:
        """Write the table as JSON, atomically."""
        write_text_atomic(Path(path), json.dumps(self.to_dict()) + "\n")

    def load(self, path: str | Path) -> None:
        """Replace this table with the one saved at ``path``; refuses a corrupt file, one saved
        for other input or action sizes, or any field out of range (naming the file and the
        field), checked in full before anything changes."""
        from .validate import read_json

        path = Path(path)
        data = read_json(path, "sgxcs Q-table file")
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"{path}: not an sgxcs Q-table file (format must be {FORMAT!r})")
        if data.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: format_version {shown(data.get('format_version'))}")
        for key, mine in (("n_inputs", self.n_inputs), ("n_actions", self.n_actions)):
            if data.get(key) != mine:
                raise ValueError(
                    f"{path}: saved for {key}={shown(data.get(key))}, this table has {key}={mine}"
                )
        try:
            params, rng, updates, states, q = self._fields(data)
        except KeyError as e:
            raise ValueError(f"{path}: bad Q-table contents (no {e})") from None
        except ValueError as e:
            raise ValueError(f"{path}: bad Q-table contents ({e})") from e
        self.params, self.rng, self.updates = params, rng, updates
        self._rows = {s.tobytes(): i for i, s in enumerate(states)}
        self._q = np.concatenate([q, np.empty((max(16, len(q)), self.n_actions))])

    def _fields(self, data: dict[str, Any]) -> tuple:
        """(params, generator, updates, states, values) of a saved table, each checked: known
        parameters, a PCG64 generator state, a count in 0..2**53, distinct bit-vector states and
        one row of values per state, each of magnitude at most VALUE_LIMIT."""
        if not isinstance(data["params"], dict):
            raise ValueError(f"params {shown(data['params'])}: expected a table")
        params = QTableParams.from_dict(data["params"])
        rng = generator_from_state(data["rng"], "rng")
        updates = count(data["updates"], "updates")
        states = _matrix(data["states"], self.n_inputs, "states")
        q = _matrix(data["q"], self.n_actions, "q")
        if states.shape[0] != q.shape[0]:
            raise ValueError(f"{states.shape[0]} states but {q.shape[0]} rows of values")
        if not ((states == 0) | (states == 1)).all():
            raise ValueError("states: expected bit vectors of 0 and 1")
        if len({s.tobytes() for s in states.astype(np.int8)}) != states.shape[0]:
            raise ValueError("states repeat; expected one row per state")
        if not (np.abs(q) <= VALUE_LIMIT).all():  # NaN fails too
            raise ValueError(f"q: a value is not finite or of magnitude over {VALUE_LIMIT:g}")
        return params, rng, updates, states.astype(np.int8), q


def _matrix(rows: Any, width: int, what: str) -> np.ndarray:
    """``rows``: a list of lists of ``width`` real numbers (not bools or strings), as float64."""
    if not isinstance(rows, list) or not all(
        isinstance(r, list) and len(r) == width
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in r)
        for r in rows
    ):  # fmt: skip
        raise ValueError(f"{what} {shown(rows)}: expected a list of rows of {width} numbers")
    try:
        return np.array(rows, dtype=np.float64).reshape(-1, width)
    except OverflowError:  # an int beyond float64's range
        raise ValueError(f"{what}: a value beyond float64's range") from None


def build(params: dict[str, Any], n_inputs: int, n_actions: int, seed: int) -> QTable:
    """The ``model = "qtable"`` builder of ``experiments.run.build``: params are ``QTableParams``
    fields."""
    return QTable(n_inputs, n_actions, QTableParams.from_dict(params), seed=seed)


__all__ = ["QTable", "QTableParams", "build"]


def _weight(weight: float) -> float:
    w = finite(weight, "weight")
    if not 0.0 < w <= 1.0:
        raise ValueError(f"weight={weight!r}: expected a factor in (0, 1]")
    return w
