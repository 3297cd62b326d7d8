"""Q* of a task whose transitions can be enumerated: value iteration over the env's own model.

An env offers its model with ``transitions()`` (on the unwrapped env, after a reset): a
:class:`Transitions` record of every reachable state and, for each state and action, the list
of its outcomes ``(probability, next state index or -1 for terminal, reward)``. Slips (an
action landing elsewhere with some probability) are outcomes like any other, so Q* here is the
expected discounted return under them. :func:`solve` turns that record into :class:`Values`:
Q*, V*, which actions are optimal, and the row of a state (``state_of(env)``), for the
diagnosis, the oracle teacher (:mod:`envs.oracle`) and the teaching metrics.

Bellman's optimality equation, iterated to its fixed point (Sutton & Barto, *Reinforcement
Learning*, 2nd ed., section 4.4): ``Q(s, a) = sum_o p_o (r_o + gamma V(s'_o))`` with
``V(s') = max_a Q(s', a)`` and ``V = 0`` past a terminal outcome.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: One outcome of an action: (probability, next state's index or TERMINAL, reward).
Outcome = tuple[float, int, float]
TERMINAL = -1
#: Relative tolerance of "optimal": Q*(s, a) >= max_a Q*(s, .) - OPTIMAL_RTOL * |max|.
OPTIMAL_RTOL = 1e-9


@dataclass(frozen=True)
class Transitions:
    """An env's enumerable model.

    - ``states``: a hashable key of every reachable state (row ``i`` of every array below);
    - ``observations``: the observation of each state, as the env's ``reset``/``step`` give it;
    - ``starts``: the indices of the start distribution's states (uniform over them, as
      every sgxcs/ env draws them);
    - ``outcomes[i][a]``: the outcomes of action ``a`` in state ``i``, their probabilities
      summing to 1.
    """

    states: tuple[Hashable, ...]
    observations: tuple[np.ndarray, ...]
    starts: tuple[int, ...]
    outcomes: tuple[tuple[tuple[Outcome, ...], ...], ...]

    def __post_init__(self) -> None:
        n = len(self.states)
        if len(self.observations) != n or len(self.outcomes) != n:
            raise ValueError(
                f"{n} states but {len(self.observations)} observations and "
                f"{len(self.outcomes)} outcome rows; expected one of each per state"
            )
        if not self.starts or any(not 0 <= s < n for s in self.starts):
            raise ValueError(f"starts={self.starts!r}: expected state indices in 0..{n - 1}")
        for i, row in enumerate(self.outcomes):
            for a, outs in enumerate(row):
                total = sum(p for p, _, _ in outs)
                if (
                    not outs
                    or abs(total - 1.0) > 1e-9
                    or any(not TERMINAL <= j < n for _, j, _ in outs)
                ):
                    raise ValueError(
                        f"state {self.states[i]!r} action {a}: outcomes {outs!r}; expected "
                        "probabilities summing to 1 and next states in -1..n_states-1"
                    )

    @property
    def n_actions(self) -> int:
        return len(self.outcomes[0])


@dataclass(frozen=True)
class Values:
    """Q* of a task and what follows from it (rows in the order of ``Transitions.states``)."""

    transitions: Transitions
    gamma: float
    q: np.ndarray  # [n_states, n_actions] Q*, the expected value (slips included)
    reward: np.ndarray  # [n_states, n_actions] expected immediate reward
    sweeps: int  # value-iteration sweeps until the fixed point
    index: dict[Hashable, int] = field(repr=False)  # state key -> row

    @property
    def v(self) -> np.ndarray:
        """V*(s) = max_a Q*(s, a)."""
        return self.q.max(axis=1)

    @property
    def optimal(self) -> np.ndarray:
        """[n_states, n_actions] bool: Q*(s, a) equals the state's max within OPTIMAL_RTOL."""
        v = self.v[:, None]
        return self.q >= v - OPTIMAL_RTOL * np.maximum(np.abs(v), 1e-300)

    def state_of(self, env: Any) -> int:
        """The row of ``env``'s current state (``env.unwrapped.state_key()``)."""
        return self.index[env.unwrapped.state_key()]

    def row_of(self, key: Hashable) -> int:
        """The row of the state with this key; ValueError naming it if unknown."""
        try:
            return self.index[key]
        except KeyError:
            raise ValueError(f"state {key!r} is not a reachable state of this task") from None


def solve(env: Any, gamma: float, *, tol: float = 1e-12, max_sweeps: int = 100_000) -> Values:
    """Q* of ``env`` (wrapped or not, reset) with discount ``gamma``, by value iteration over
    ``env.unwrapped.transitions()`` until no value moves by more than ``tol`` (relative to the
    largest |Q|): deterministic tasks reach the exact fixed point in as many sweeps as their
    longest optimal path."""
    return solve_transitions(env.unwrapped.transitions(), gamma, tol=tol, max_sweeps=max_sweeps)


def solve_transitions(
    t: Transitions, gamma: float, *, tol: float = 1e-12, max_sweeps: int = 100_000
) -> Values:
    """:func:`solve` of an explicit :class:`Transitions` record."""
    gamma = float(gamma)
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma={gamma!r} is not valid; expected a discount in [0, 1)")
    n, n_actions = len(t.states), t.n_actions
    cell, prob, nxt, rew = [], [], [], []
    for i, row in enumerate(t.outcomes):
        if len(row) != n_actions:
            raise ValueError(f"state {t.states[i]!r} has {len(row)} actions; expected {n_actions}")
        for a, outs in enumerate(row):
            for p, j, r in outs:
                cell.append(i * n_actions + a)
                prob.append(p)
                nxt.append(j)
                rew.append(r)
    cell_a, prob_a = np.asarray(cell), np.asarray(prob, dtype=float)
    nxt_a, rew_a = np.asarray(nxt), np.asarray(rew, dtype=float)
    live = nxt_a >= 0
    safe = np.maximum(nxt_a, 0)
    size = n * n_actions
    reward = np.bincount(cell_a, weights=prob_a * rew_a, minlength=size).reshape(n, n_actions)
    q = np.zeros((n, n_actions))
    sweeps = 0
    while True:
        sweeps += 1
        v = q.max(axis=1)
        backed = prob_a * (rew_a + np.where(live, gamma * v[safe], 0.0))
        new = np.bincount(cell_a, weights=backed, minlength=size).reshape(n, n_actions)
        delta = float(np.max(np.abs(new - q)))
        q = new
        if delta <= tol * max(float(np.max(np.abs(q))), 1.0):
            break
        if sweeps >= max_sweeps:
            raise RuntimeError(f"value iteration did not converge in {max_sweeps} sweeps")
    index = {key: i for i, key in enumerate(t.states)}
    if len(index) != n:
        raise ValueError("Transitions.states has duplicate keys; expected one key per state")
    return Values(t, gamma, q, reward, sweeps, index)


def build_transitions(
    states: Sequence[Hashable],
    observations: Sequence[np.ndarray],
    starts: Sequence[Hashable],
    n_actions: int,
    outcomes: Callable[[Hashable, int], Iterable[tuple[float, Hashable | None, float]]],
) -> Transitions:
    """A :class:`Transitions` from state keys: ``outcomes(key, action)`` gives
    ``[(probability, next key or None for terminal, reward), ...]``; outcomes with the same
    next state and reward are merged (their probabilities added), zero-probability ones dropped."""
    states = tuple(states)
    index = {k: i for i, k in enumerate(states)}
    rows = []
    for key in states:
        row = []
        for a in range(n_actions):
            merged: dict[tuple[int, float], float] = {}
            for p, nk, r in outcomes(key, a):
                if p > 0.0:
                    slot = (TERMINAL if nk is None else index[nk], float(r))
                    merged[slot] = merged.get(slot, 0.0) + float(p)
            row.append(tuple((p, j, r) for (j, r), p in merged.items()))
        rows.append(tuple(row))
    return Transitions(states, tuple(observations), tuple(index[s] for s in starts), tuple(rows))


def fewest_expected_steps(t: Transitions, *, tol: float = 1e-12, max_sweeps: int = 100_000
                          ) -> np.ndarray:  # fmt: skip
    """[n_states] the fewest expected steps to the end of the problem from each state,
    ``E(s) = min_a (1 + sum_o p_o E(s'_o))`` with ``E = 0`` past a terminal outcome (a
    stochastic shortest path, by value iteration from 0). Without slips it is the BFS distance
    to the goal; with slips, the mean steps of the best policy, the optimum a run's mean
    steps can reach (every terminal outcome of a Woods/Maze task is food)."""
    n, n_actions = len(t.states), t.n_actions
    cell, prob, nxt = [], [], []
    for i, row in enumerate(t.outcomes):
        for a, outs in enumerate(row):
            for p, j, _r in outs:
                if j != TERMINAL:
                    cell.append(i * n_actions + a)
                    prob.append(p)
                    nxt.append(j)
    cell_a, prob_a, nxt_a = np.asarray(cell, dtype=np.int64), np.asarray(prob), np.asarray(nxt)
    e = np.zeros(n)
    for _ in range(max_sweeps):
        go = np.bincount(cell_a, weights=prob_a * e[nxt_a], minlength=n * n_actions)
        new = (1.0 + go.reshape(n, n_actions)).min(axis=1)
        done = float(np.max(np.abs(new - e))) <= tol * max(float(new.max()), 1.0)
        e = new
        if done:
            return e
    raise RuntimeError(f"expected steps did not converge in {max_sweeps} sweeps")


def policy_return(values: Values, *, tol: float = 1e-12, max_sweeps: int = 100_000) -> np.ndarray:
    """[n_states] the expected undiscounted total reward of the greedy policy of Q* (its first
    optimal action in each state) until the problem ends (the policy must end it surely)."""
    t = values.transitions
    act = values.optimal.argmax(axis=1)
    g = np.zeros(len(t.states))
    for _ in range(max_sweeps):
        new = np.array([sum(p * (r + (g[j] if j != TERMINAL else 0.0))
                            for p, j, r in t.outcomes[i][act[i]])
                        for i in range(len(t.states))])  # fmt: skip
        done = float(np.max(np.abs(new - g))) <= tol * max(float(np.max(np.abs(new))), 1.0)
        g = new
        if done:
            return g
    raise RuntimeError(f"the greedy policy's return did not converge in {max_sweeps} sweeps")
