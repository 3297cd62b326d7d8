"""Lines 15-18 of Algorithm 1 (the Task Model's update and the Social Model's single-step one)
for a Task Model and a Social Model that are both XCS, with one set of checks and, where the
step ends the problem, one compiled call.

The agent's general path calls ``task.learn`` then ``social.learn(signal, action, reward)``:
the action and the reward checked twice, two Python frames and, at the end of a problem, two
compiled calls (``update_members`` of the Task Model's [A], ``learn_now`` of the Social
Model's). ``learn_pair`` does the same work in the same order, each model drawing from its own
generator as before, so every population, time and random state comes out the same; it takes
only the common case (the Task Model acted in ``state`` with ``action``, the Social Model's
signal was checked by that step's ``act_guided``) and otherwise makes the two calls.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numba import njit

from .checks import bounded_reward
from .cycle import _LEARN_NOW, _Compiled, learn_now, update_members

if TYPE_CHECKING:
    from .xcs import XCS


@njit(cache=True)
def learn_pair_now(T, uids, x, reward, t, prm, rng, as_sub, ga, S, s, action, s_t, s_mna, s_prm,
                   s_rng, s_as_sub):  # fmt: skip
    """The last step of a problem for both models: ``update_members`` of the Task Model's [A]
    (``uids``, in x) toward ``reward``, then ``learn_now`` of the Social Model's [A](s, action)
    toward the same reward (its GA on). Returns the size of the Social Model's [A]."""
    update_members(T, uids, x, reward, t, prm, rng, True, as_sub, ga)
    return learn_now(S, s, action, reward, s_t, s_mna, s_prm, s_rng, True, s_as_sub, True)


_LEARN_PAIR_NOW = _Compiled(learn_pair_now)


def learn_pair(
    task: XCS, social: XCS, state: Any, action: int, reward: float, next_state: Any, done: bool,
    signal: Any, *, ga: bool = True,
) -> None:  # fmt: skip
    """``task.learn(state, action, reward, next_state, done, ga=ga)`` then
    ``social.learn(signal, action, reward, None, True)``: exactly their result, errors
    included (both refuse a bad action or reward before changing anything)."""
    chosen = task._chosen
    if (
        chosen is None
        or chosen[0] is not state
        or chosen[1] != action
        or task._pending is not None
        or social._checked is not signal
        or social._chosen is not None
        or social._pending is not None
    ):
        task.learn(state, action, reward, next_state, done, ga=ga)
        social.learn(signal, action, reward, None, True)
        return
    task._checked = None  # the order of ``task.learn``'s checks, and what a refusal leaves
    a = task._action(action)
    r = bounded_reward(reward)
    if not done:
        nx = task._state(next_state) if next_state is not None else None
        if nx is None:
            raise ValueError("next_state is None for a step that is not done")
        social._checked = None
        task.time += 1
        social.time += 1
        task._chosen = None
        task._pending = (chosen[2], state, r, nx, bool(ga))
        _LEARN_NOW.call(
            social.population.packed, signal, a, r, social.time, social._mna, social._params,
            social.rng, True, social._do_as_sub, True,
        )  # fmt: skip
        return
    social._checked = None
    task.time += 1
    social.time += 1
    task._chosen = None
    _LEARN_PAIR_NOW.call(
        task.population.packed, chosen[2], state, r, task.time, task._params, task.rng,
        task._do_as_sub, bool(ga), social.population.packed, signal, a, social.time,
        social._mna, social._params, social.rng, social._do_as_sub,
    )  # fmt: skip
