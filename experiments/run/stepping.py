"""``env.step`` past gymnasium's standard wrappers once they have nothing left to check.

``gymnasium.make`` wraps an env as TimeLimit(OrderEnforcing(PassiveEnvChecker(env))). Once the
checker has checked its first steps, the chain only counts the problem's steps (TimeLimit,
truncating at ``max_episode_steps``) and refuses a step before a reset (OrderEnforcing): ~4 µs a
step, more than the button task's own step. :class:`Stepper` does exactly that itself, keeping
the wrappers' own counters, so an env stepped through it is in the state the chain would leave
it in. A chain of any other shape (a user's wrapper, another order) is stepped as it is.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.error import ResetNeeded
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit


class Stepper:
    """``step(action)`` with the result of ``env.step(action)``, taken past the standard chain
    of ``gymnasium.make`` where it is that chain."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self._chain = _standard_chain(env)

    def __call__(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        chain = self._chain
        if chain is None:
            return self.env.step(action)
        limit, order, checker, inner = chain
        if not (checker.checked_step and checker.checked_data_reuse):
            return self.env.step(action)  # the checker's first steps: it checks them itself
        if not order._has_reset:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        observation, reward, terminated, truncated, info = inner.step(action)
        limit._elapsed_steps += 1
        if limit._elapsed_steps >= limit._max_episode_steps:
            truncated = True
        return observation, reward, terminated, truncated, info


Chain = tuple[TimeLimit, OrderEnforcing, PassiveEnvChecker, Any]


def _standard_chain(env: gym.Env) -> Chain | None:
    """(TimeLimit, OrderEnforcing, PassiveEnvChecker, the env) when ``env`` is exactly that
    chain with a time limit (the classes themselves, not subclasses: their ``step`` is the one
    reproduced here), else None."""
    limit = env
    if type(limit) is not TimeLimit or limit._max_episode_steps is None:
        return None
    order = limit.env
    if type(order) is not OrderEnforcing:
        return None
    checker = order.env
    if type(checker) is not PassiveEnvChecker:
        return None
    inner = checker.env
    if isinstance(inner, gym.Wrapper):
        return None
    needed = ("_elapsed_steps", "_max_episode_steps")
    if not all(hasattr(limit, n) for n in needed) or not hasattr(order, "_has_reset") or not all(
        hasattr(checker, n) for n in ("checked_step", "checked_data_reuse")
    ):
        return None  # another gymnasium's wrappers: step through them
    return limit, order, checker, inner
