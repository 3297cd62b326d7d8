"""The oracle teacher: the paper's kind of signal, given from Q* on any task whose transitions
can be enumerated (``transitions()``, :mod:`envs.values`): Woods/Maze, the button task, slips
included.

Its signal is a :class:`~envs.signals.Signal` ``(head, pointing)``, unlabeled bits to the agent:

- the head movement judges the **state**: a nod iff the current state is one from which an
  optimal action (under Q*) can end the problem with a positive reward (the goal is one
  optimal step away), a shake elsewhere;
- the pointing is the optimal next action when only one action is optimal, and "no opinion"
  (:meth:`OracleTeacher.no_opinion`, no pointing bit set) where several are.

Why a judgement of the state and not "the last action was optimal": Algorithm 1's Contingency
Model maps task states to signals and stands in for the teacher where it is silent, so a signal
that is a function of the state is one it can learn exactly; a verdict on the last action is
not (one state is reached by good and bad moves alike). The definition chosen is also the
paper's head movement on the button task: a nod iff the robot gazes at the target (pressing,
optimal there, ends the problem with +1000). In reward mode the nods mark exactly the states
whose optimal action is rewarded at once, those the "terminal" reading bootstraps.

On the button task the oracle's pointing is over the actions (press, gaze at 0..N-1), not
over the buttons: it points at "gaze at the target" where the robot looks elsewhere (the
paper's pointing at the target, one action further) and at "press" where it looks at the
target (the paper points at the target there too): docs/tasks.md measures the two signals.

Every option of the paper's teacher applies (engagement, consistency, inverted, ask_for_help,
budget): :class:`OracleTeacher` is the paper's :class:`~envs.teacher.Teacher` with the signal
of each state replaced, so its draws are the paper's teacher's own code (a wrong signal has its
head flipped and points uniformly at one of the other pointings, "no opinion" among them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from envs._checks import check_int
from envs.encoding import SignalEncoder, _bit_vector
from envs.signals import HEADS, NOD, SHAKE, Signal
from envs.teacher import Teacher
from envs.values import TERMINAL, Values, solve

#: The discount of the oracle's Q* unless ``gamma`` is given (Butz & Wilson's XCS gamma; the
#: optimal policy of a deterministic task does not depend on it).
DEFAULT_GAMMA = 0.71


class OracleSignalEncoder(SignalEncoder):
    """An oracle's signal as head bits + one-hot pointing over the actions: ``n_pointings`` is
    the actions + 1, the last being "no opinion", whose pointing bits are all 0
    (``len(heads) + n_actions`` bits)."""

    def __init__(self, n_pointings: int, heads: tuple[str, ...] = HEADS) -> None:
        super().__init__(check_int("n_pointings", n_pointings, 2), heads)
        self.n_bits -= 1  # "no opinion" has no bit

    def __call__(self, signal: Signal) -> np.ndarray:
        bits = self._cache.get(signal) if type(signal) is Signal else None
        if bits is None:
            if (
                not isinstance(signal, Signal)
                or signal.head not in self.heads
                or not (0 <= signal.pointing < self.n_buttons)
            ):
                raise ValueError(
                    f"signal={signal!r}: expected Signal(head in {self.heads}, pointing in "
                    f"0..{self.n_buttons - 1}, {self.n_buttons - 1} = no opinion)"
                )
            k = len(self.heads)
            bits = np.zeros(self.n_bits, dtype=np.int8)
            bits[self.heads.index(signal.head)] = 1
            if signal.pointing < self.n_buttons - 1:
                bits[k + signal.pointing] = 1
            self._cache[signal] = bits
        return bits

    def decode(self, bits: Sequence[int] | np.ndarray) -> Signal:
        arr = _bit_vector(bits, self.n_bits, "signal")
        k = len(self.heads)
        head, point = arr[:k], np.flatnonzero(arr[k:])
        if head.sum() != 1 or point.size > 1:
            raise ValueError(f"bits {arr.tolist()}: expected one head bit and at most one "
                             "pointing bit")  # fmt: skip
        pointing = int(point[0]) if point.size else self.n_buttons - 1
        return Signal(self.heads[int(np.flatnonzero(head)[0])], pointing)


class OracleTeacher(Teacher):
    """A teacher who knows Q* of the task it watches (see the module doc for its signal).

    ``n_buttons`` (the paper's teacher's name, kept for its options' code) is here the number
    of pointings: the env's actions + 1 ("no opinion", :attr:`no_opinion`). The true state is
    read from the env (``env.unwrapped.state_key()``), as the paper's teacher reads the target.
    """

    def __init__(self, env: Any, *, gamma: float = DEFAULT_GAMMA, **options: Any) -> None:
        task = env.unwrapped
        if not callable(getattr(task, "transitions", None)) or not callable(
            getattr(task, "state_key", None)
        ):
            raise ValueError(
                f"teacher.kind='oracle' needs an env whose transitions can be enumerated "
                f"(transitions() and state_key(), envs.values); {type(task).__name__} has not"
            )
        n_actions = int(env.action_space.n)
        super().__init__(n_actions + 1, env=None, **options)
        g = float(gamma) if isinstance(gamma, int | float) and not isinstance(gamma, bool) else -1
        if not 0.0 <= g < 1.0:
            raise ValueError(f"gamma={gamma!r} is not valid; expected a discount in [0, 1)")
        self.gamma = g
        self.env = env
        self.n_actions = n_actions
        self.values: Values | None = None
        self._table: list[Signal] = []
        self._by_obs: dict[bytes, list[int]] = {}
        self._obs_layout: Any = object()

    @property
    def no_opinion(self) -> int:
        """The pointing of "no opinion" (several actions are optimal): the last pointing."""
        return self.n_actions

    def _solve(self) -> Values:
        """Q* and the signal of every state, once (the env must have been reset)."""
        if self.values is None:
            v = solve(self.env, self.gamma)
            goal = np.zeros(v.q.shape, dtype=bool)
            for i, row in enumerate(v.transitions.outcomes):
                for a, outs in enumerate(row):
                    goal[i, a] = any(j == TERMINAL and r > 0 and p > 0 for p, j, r in outs)
            nod = (v.optimal & goal).any(axis=1)
            table = []
            for i in range(len(v.transitions.states)):
                best = np.flatnonzero(v.optimal[i])
                pointing = int(best[0]) if best.size == 1 else self.no_opinion
                table.append(Signal(NOD if nod[i] else SHAKE, pointing))
            self.values, self._table = v, table
        return self.values

    def signal_of_row(self, row: int) -> Signal:
        """The right signal of the state in row ``row`` of :attr:`values`."""
        self._solve()
        return self._table[row]

    def correct_signal(self, task_state: Sequence[int] | np.ndarray) -> Signal:
        """The right signal of ``task_state``: the env's current state's when ``task_state`` is
        its observation, else that of the states with that observation (ValueError where
        states that look alike have different signals: the oracle judges states, not
        observations; :meth:`signal_of_row` answers for a state)."""
        v = self._solve()
        row = v.index.get(self.env.unwrapped.state_key())  # None on a terminal state (food)
        obs = np.asarray(task_state)
        if row is not None and np.array_equal(self._observation(row), obs):
            return self._table[row]
        return self._signal_of_observation(obs)

    def _observation(self, row: int) -> np.ndarray:
        self._refresh_observations()
        return self._observations[row]

    def _refresh_observations(self) -> None:
        """The observations of the states, again when the env has laid itself out anew (the
        button task's ``layout_id``)."""
        task = self.env.unwrapped
        layout = getattr(task, "layout_id", None)
        if layout != self._obs_layout:
            t = self.values.transitions if layout is None and self.values else task.transitions()
            self._observations = [np.asarray(o) for o in t.observations]
            self._by_obs = {}
            for i, o in enumerate(self._observations):
                self._by_obs.setdefault(o.tobytes(), []).append(i)
            self._obs_layout = layout

    def _signal_of_observation(self, obs: np.ndarray) -> Signal:
        self._refresh_observations()
        key = np.asarray(obs, dtype=self._observations[0].dtype).tobytes()
        rows = self._by_obs.get(key)
        if rows is None:
            raise ValueError(f"task_state={obs.tolist()!r} is not an observation of this task")
        signals = {self._table[i] for i in rows}
        if len(signals) > 1:
            raise ValueError(
                f"task_state={obs.tolist()!r} is the observation of {len(rows)} states with "
                f"different signals {sorted(signals, key=str)}; the oracle judges the env's "
                "current state (or a state's row: signal_of_row)"
            )
        return signals.pop()


#: The ``[teacher]`` options of the oracle: the paper's teacher's, and Q*'s discount.
ORACLE_OPTIONS = ("engagement", "consistency", "inverted", "ask_for_help", "budget", "gamma")


def oracle_teacher(env: Any, options: dict[str, Any], seed: int, encode_state: Any):
    """The oracle teacher (:class:`OracleTeacher`) and its encoder (:class:`OracleSignalEncoder`)
    for any env with ``transitions()``."""
    unknown = sorted(set(options) - set(ORACLE_OPTIONS))
    if unknown:
        raise ValueError(
            f"unknown teacher option(s) {unknown} for the oracle; expected some of "
            f"{list(ORACLE_OPTIONS)}"
        )
    teacher = OracleTeacher(env, seed=seed, **options)
    return teacher, OracleSignalEncoder(teacher.n_actions + 1)
