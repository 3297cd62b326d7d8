"""XCS (Wilson 1995; Butz & Wilson 2001) over ternary conditions, with the paper's max-fitness
prediction beside the fitness-weighted system prediction.

The model follows the Model protocol: ``act`` forms the match set [M] (covering up to θmna
actions) and the prediction array; ``learn`` forms the action set [A] of the transition's state
and action, updates it toward ``reward`` (end of problem) or ``reward + γ max PA(next_state)``
(Butz & Wilson's update of [A]-1, computed once the next state is known) and runs the GA in it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from . import validate
from .checks import REWARD_LIMIT, bounded_reward, finite
from .config import XCSConfig
from .cycle import (
    _ACT_STEP,
    _COVERED_ACTION_SET,
    _LEARN_NOW,
    _NO_UIDS,
    _PREDICT_STATE,
    _TARGETS_OK,
    _UPDATE_EACH,
    _UPDATE_MEMBERS,
    _UPDATE_PREVIOUS,
    GA_AT,
    UPDATE_AT,
    bits_ok,
)
from .files import write_text_atomic
from .ga import ga_array, ga_params
from .guided import _GUIDED_ACT
from .population import META_MACRO, META_MICRO, Population
from .protocols import Model, Prediction
from .random import new_state, state_to_list
from .rules import Rule, _bits_string, condition_string, format_rules, parse_condition
from .update import update_array, update_params

FORMAT, FORMAT_VERSION = validate.FORMAT, validate.FORMAT_VERSION
_INT8 = np.dtype(np.int8)
_F64 = np.dtype(np.float64)
_BOOL = np.dtype(np.bool_)
_BITS = bytes((0, 1))


def _ready(a: Any, dtype: np.dtype) -> bool:
    """``a`` is already what a compiled entry point takes: a C-contiguous, aligned, writeable
    array of ``dtype`` (so no ``np.require`` copy or check is needed)."""
    return type(a) is np.ndarray and a.dtype is dtype and a.flags.carray


class XCS(Model):
    """An XCS classifier system for ``n_inputs`` bits and ``n_actions`` actions.

    All its random draws come from its own generator state ``self.rng`` (xoshiro256**, seeded
    from ``seed``), so two instances in one process never share random state.

    Multi-step learning follows Butz & Wilson's loop (and XCSJava's): ``act`` forms [M], the
    prediction array and [A]; ``learn`` of a step that is not the last keeps that [A] as [A]-1
    with its reward, and the next ``act`` (in the next state) updates it toward
    ρ-1 + γ max PA of that step, after choosing its own action, then runs the GA in [A]-1. A step
    that ends the problem updates [A] at once. When no ``act`` in the next state follows (the
    problem was cut off, or ``learn`` is called twice), the pending update is made with the
    prediction array of a freshly generated [M] of the next state.
    """

    weights_targets = True  # learn_target scales its rates by ``weight``
    save_suffix = ".json"  # ``save`` writes ``to_dict`` as JSON

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        config: XCSConfig | None = None,
        seed: int | None = None,
    ):
        n_inputs, n_actions = validate.xcs_sizes(n_inputs, n_actions)
        self.n_inputs, self.n_actions = n_inputs, n_actions
        self.config = validate.xcs_config(config, self.n_actions)
        self.rng = new_state(seed)
        self.population = Population(self.n_inputs, self.n_actions, self.config.N + n_actions + 4)
        self.time = 0
        self._configure()
        self._clear_sets()

    def _configure(self) -> None:
        c = self.config
        # the parameters as one float array (``cycle.params_from``), the cheap form for the
        # compiled entry points, and its parts by name
        cover = np.array([c.p_hash, c.p_init, c.epsilon_init, c.f_init], dtype=np.float64)
        g, u = ga_array(ga_params(c, self.n_actions)), update_array(update_params(c))
        p = self._params = np.concatenate([cover, g, u])
        self._cover, self._g, self._u = p[:GA_AT], p[GA_AT:UPDATE_AT], p[UPDATE_AT:]
        self._mna = min(c.mna(self.n_actions), self.n_actions)
        self._micro = c.confident_by == "micro_fitness"
        self._gamma = float(c.gamma)
        self._do_as_sub = bool(c.do_action_set_subsumption)
        self._shape = (self.n_inputs,)
        # [A]'s uids, written by the compiled act into each in turn (the other may hold the
        # [A]-1 it updates): _chosen and _pending keep views of them, no fresh array a step
        cap = self.population.capacity
        self._uid_buffers = (np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64))
        self._turn = 0

    def _clear_sets(self) -> None:
        #: [A] of the last ``act``: (state, action, uids), until ``learn`` takes it.
        self._chosen: tuple[np.ndarray, int, np.ndarray] | None = None
        #: [A]-1 awaiting the next state's prediction array: (uids, σ-1, ρ-1, next state, ga).
        self._pending: tuple[np.ndarray, np.ndarray, float, np.ndarray, bool] | None = None
        #: a state checked for the next ``learn`` (a Social Model's signal, checked by the Task
        #: Model's ``act_guided`` of the same step), taken by that ``learn`` and forgotten by any
        #: other call that reads a state (``predict``, ``learn_target(s)``)
        self._checked: np.ndarray | None = None

    # -- input checks ---------------------------------------------------------------------------
    def _state(self, state: Any) -> np.ndarray:
        """``state`` as a C-contiguous, aligned, writeable int8 bit vector (what the compiled
        entry points are resolved for), refused with a clear error when it is not bits."""
        if (type(state) is np.ndarray and state.dtype is _INT8 and state.shape == self._shape
                and state.flags.carray and not state.tobytes().translate(None, _BITS)):  # fmt: skip
            return state  # the common case, checked without a compiled call
        x = state if type(state) is np.ndarray else np.asarray(state)
        if x.shape != (self.n_inputs,):
            raise ValueError(
                f"state of shape {x.shape}; expected a bit vector of shape ({self.n_inputs},)"
            )
        if x.dtype != np.int8:
            if x.dtype.kind not in "biuf":
                raise ValueError(f"state {state!r} of dtype {x.dtype}; expected bits 0/1")
            if x.dtype.kind == "f" and not np.isfinite(x).all():
                raise ValueError(f"state {x.tolist()} has non-finite values; expected bits 0/1")
            x = x.astype(np.int8)
            if not np.array_equal(x, state):
                raise ValueError(f"state {np.asarray(state).tolist()} is not made of bits 0/1")
        if not bits_ok(x):
            raise ValueError(f"state {x.tolist()} has values other than 0 and 1")
        return x if x.flags.carray else np.require(x, requirements="CAW")

    def _action(self, action: Any) -> int:
        a = int(action)
        if not 0 <= a < self.n_actions or a != action:
            raise ValueError(f"action {action!r} out of range; expected 0..{self.n_actions - 1}")
        return a

    # -- the Model protocol ------------------------------------------------------------------------
    def predict(self, state: Any) -> Prediction:
        """The prediction array of ``state`` from the classifiers that match it now: a query,
        it changes nothing (no covering; an action no classifier advocates has no support)."""
        x = self._state(state)
        self._checked = None  # a signal handed over is trusted by the very next learn only
        values, support = np.empty((4, self.n_actions)), np.empty(self.n_actions, dtype=_BOOL)
        _PREDICT_STATE.call(self.population.packed, x, self.n_actions, self._micro, values, support)
        system, confident, experience, error = values  # fresh arrays each call, filled there
        return Prediction(system, confident, support, experience, error)

    def act(self, state: Any, explore: bool) -> int:
        """One decision: [M] (covering), prediction array, a random supported action when
        exploring or the best one (ties broken at random), [A]; then the pending [A]-1 update
        when ``state`` is the state it awaits."""
        prev = self._pending
        # the state an [A]-1 awaits was checked by the ``learn`` that left it (the common case)
        x = state if prev is not None and state is prev[3] else self._state(state)
        if prev is not None and prev[3] is not x and prev[3].tobytes() != x.tobytes():
            self._flush()
            prev = None
        prev_uids, prev_x, prev_r, prev_ga = (
            (prev[0], prev[1], prev[2], prev[4]) if prev is not None else (_NO_UIDS, x, 0.0, False)
        )
        self._pending = None  # consumed by the call (so an interrupted call leaves no double
        self._chosen = None  # update behind), and [A] known only once it returns
        out = self._uid_buffers[self._turn]
        action, k = _ACT_STEP.call(
            self.population.packed, x, self.time, self._mna, self._params, self.rng,
            bool(explore), prev_uids, prev_x, prev_r, self._gamma, prev_ga, self._do_as_sub, out,
        )  # fmt: skip
        self._turn ^= 1
        self._chosen = (x, action, out[:k])
        return action

    def act_guided(
        self, state: Any, explore: bool, social: XCS, signal: Any, ends: np.ndarray, boot: tuple
    ) -> tuple[int, int] | None:
        """Lines 8-13 of Algorithm 1 in one compiled call (``sgxcs.guided``), for a Social Model
        that is an XCS too: ``social``'s prediction array of the social state ``signal``, the
        actions the agent's reading selects moved toward their social values (as
        ``learn_targets``), then ``act``. ``ends``: the actions seen to end a problem from
        ``signal`` (the "terminal" reading); ``boot``: the agent's reading as (confident,
        reading code, threshold, gate, gate experience, gate error, experience, ga, weight).
        Returns (action, actions bootstrapped), exactly what the separate calls give; None
        (nothing done) where an [A]-1 awaits another state than ``state``: the caller then
        makes the separate calls, whose order the flush of that [A]-1 depends on."""
        prev = self._pending
        x = state if prev is not None and state is prev[3] else self._state(state)  # as ``act``
        s = social._checked = social._state(signal)  # for the Social Model's ``learn`` after it
        if prev is not None and prev[3] is not x and prev[3].tobytes() != x.tobytes():
            return None
        confident, reading, threshold, gate, gate_exp, gate_err, experience, ga, weight = boot
        prev_uids, prev_x, prev_r, prev_ga = (
            (prev[0], prev[1], prev[2], prev[4]) if prev is not None else (_NO_UIDS, x, 0.0, False)
        )
        self._pending = None  # as in ``act``
        self._chosen = None
        out = self._uid_buffers[self._turn]
        action, k, n = _GUIDED_ACT.call(
            self.population.packed, social.population.packed, x, s, self.time, self._mna,
            self._params, self.rng, bool(explore), prev_uids, prev_x, prev_r, self._gamma,
            prev_ga, self._do_as_sub, social._micro, confident, reading, threshold, ends, gate,
            gate_exp, gate_err, experience, self._do_as_sub and experience, ga, weight,
            REWARD_LIMIT, out,
        )  # fmt: skip
        if n < 0:  # a social value beyond the targets' range: nothing was changed
            self._pending = prev
            p = social.predict(s)
            raise ValueError(
                f"targets {p.confident.tolist() if confident else p.system.tolist()}: expected "
                f"finite magnitudes at most {REWARD_LIMIT:g} where the mask is set"
            )
        self._turn ^= 1
        self._chosen = (x, action, out[:k])
        return action, n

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
        """One learning step from the environment. [A] is the set the last ``act`` formed for
        (state, action), or else a freshly generated one (with covering). At the end of a
        problem (``done``) [A] moves toward ``reward`` now; otherwise it becomes [A]-1, updated
        toward ``reward + γ max PA(next_state)`` by the next step (see the class docstring).
        ``ga``: the GA may run in [A] (False: the update-only exploit learning of xcsf)."""
        chosen, checked = self._chosen, self._checked
        self._checked = None
        # the state of the last act was checked there (the common case: learn follows act), as
        # was a signal that ``act_guided`` handed over
        x = state if (chosen is not None and state is chosen[0]) or state is checked else (
            self._state(state)
        )  # fmt: skip
        a = self._action(action)
        r = bounded_reward(reward)
        nx = None if done else self._state(next_state) if next_state is not None else None
        if not done and nx is None:
            raise ValueError("next_state is None for a step that is not done")
        if self._pending is not None:
            self._flush()
        self.time += 1
        self._chosen = None
        if (
            chosen is not None
            and chosen[1] == a
            and (chosen[0] is x or chosen[0].tobytes() == x.tobytes())
        ):
            uids = chosen[2]
        elif done:  # a fresh [A], updated at once: one compiled call
            _LEARN_NOW.call(
                self.population.packed, x, a, r, self.time, self._mna, self._params, self.rng,
                True, self._do_as_sub, bool(ga),
            )  # fmt: skip
            return
        else:
            uids = _COVERED_ACTION_SET.call(
                self.population.packed, x, a, self.time, self._mna, self._params, self.rng,
            )  # fmt: skip
        if done:
            _UPDATE_MEMBERS.call(
                self.population.packed, uids, x, r, self.time, self._params, self.rng, True,
                self._do_as_sub, bool(ga),
            )  # fmt: skip
        else:
            self._pending = (uids, x, r, nx, bool(ga))

    def _flush(self) -> None:
        """Make the pending [A]-1 update with a fresh [M] of the state it awaits."""
        uids, prev_x, r, nx, ga = self._pending
        self._pending = None
        _UPDATE_PREVIOUS.call(
            self.population.packed, uids, prev_x, r, nx, self.time, self._mna, self._params,
            self.rng, self._gamma, ga, self._do_as_sub,
        )  # fmt: skip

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
        """Move [A](state, action) toward ``target`` (the social bootstrap of Algorithm 1,
        line 11), generating [M](state) first (with covering) as a real step would.
        ``experience``: the update counts as experience (exp + 1, MAM); ``ga``: the GA may run
        in that action set (the time does not advance either way); ``weight``: the update's
        learning rates are scaled by it (a virtual update weaker than a real one)."""
        x = self._state(state)
        a = self._action(action)
        v = bounded_reward(target, "target")
        targets = np.zeros(self.n_actions)
        targets[a] = v
        mask = np.zeros(self.n_actions, dtype=np.bool_)
        mask[a] = True
        self._update_each(x, targets, mask, experience, ga, weight)

    def learn_targets(
        self,
        state: Any,
        targets: np.ndarray,
        mask: np.ndarray,
        *,
        experience: bool = True,
        ga: bool = False,
        weight: float = 1.0,
    ) -> None:
        """``learn_target(state, a, targets[a])`` for every action with ``mask[a]``, in action
        order, in one compiled call (exactly the same result as the loop)."""
        x = self._state(state)
        t = targets if _ready(targets, _F64) else np.require(targets, np.float64, "CAW")
        m = mask if _ready(mask, _BOOL) else np.require(mask, np.bool_, "CAW")
        if t.shape != (self.n_actions,) or m.shape != (self.n_actions,):
            raise ValueError(
                f"targets {t.shape} / mask {m.shape}: expected shape ({self.n_actions},) each"
            )
        if not _TARGETS_OK.call(t, m, REWARD_LIMIT):  # finite and bounded where the mask is set
            if not np.isfinite(t[m]).all():
                raise ValueError(f"targets {t.tolist()} are not finite where mask is set")
            raise ValueError(f"targets {t.tolist()}: expected magnitudes at most {REWARD_LIMIT:g}")
        self._update_each(x, t, m, experience, ga, weight)

    def _update_each(self, x, targets, mask, experience: bool, ga: bool, weight: float) -> None:
        w = weight if type(weight) is float and 0.0 < weight <= 1.0 else finite(weight, "weight")
        if not 0.0 < w <= 1.0:
            raise ValueError(f"weight={weight!r}: expected a factor in (0, 1]")
        self._checked = None  # as in ``predict``
        _UPDATE_EACH.call(
            self.population.packed, x, targets, mask, self.time, self._mna, self._params,
            self.rng, bool(experience), self._do_as_sub and bool(experience),
            bool(ga), w,
        )  # fmt: skip

    def size(self) -> int:
        """Number of macro-classifiers."""
        return self.population.n_macro

    def micro_size(self) -> int:
        """Number of micro-classifiers (sum of numerosities)."""
        return self.population.n_micro

    @property
    def capacity(self) -> int:
        """N: the most micro-classifiers the population holds."""
        return self.config.N

    def sizes(self) -> tuple[int, int]:
        """(``size()``, ``micro_size()``) in one call: what the runner records every problem."""
        m = self.population.meta
        return int(m[META_MACRO]), int(m[META_MICRO])

    # -- readable rules ---------------------------------------------------------------------------
    def rules(self) -> list[Rule]:
        """The macro-classifiers, most numerous first (ties in population order)."""
        p = self.population
        n = p.n_macro
        out = [
            Rule(
                condition=condition_string(p.cond[i]),
                action=int(p.act[i]),
                prediction=float(p.pred[i]),
                error=float(p.err[i]),
                fitness=float(p.fit[i]),
                experience=int(p.exp[i]),
                numerosity=int(p.num[i]),
            )
            for i in range(n)
        ]
        out.sort(key=lambda r: -r.numerosity)
        return out

    # -- persistence ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: parameters, time, random state, population."""
        p = self.population
        n = p.n_macro
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "n_inputs": self.n_inputs,
            "n_actions": self.n_actions,
            "time": self.time,
            "config": self.config.to_dict(),
            "rng": state_to_list(self.rng),
            "classifiers": [
                {
                    "condition": condition_string(p.cond[i]),
                    "action": int(p.act[i]),
                    "prediction": float(p.pred[i]),
                    "error": float(p.err[i]),
                    "fitness": float(p.fit[i]),
                    "action_set_size": float(p.aset[i]),
                    "experience": int(p.exp[i]),
                    "time_stamp": int(p.ts[i]),
                    "numerosity": int(p.num[i]),
                    "uid": int(p.uid[i]),
                    "mutation_rate": float(p.mu[i]),
                }
                for i in range(n)
            ],
            "next_uid": int(p.meta[3]),
            "chosen": None if self._chosen is None else {
                "state": _bits_string(self._chosen[0]), "action": self._chosen[1],
                "uids": self._chosen[2].tolist(),
            },
            "pending": None if self._pending is None else {
                "uids": self._pending[0].tolist(), "state": _bits_string(self._pending[1]),
                "reward": self._pending[2], "next_state": _bits_string(self._pending[3]),
                "ga": self._pending[4],
            },
        }  # fmt: skip

    def save(self, path: str | Path) -> None:
        """Write the model as JSON (see ``to_dict``), atomically."""
        write_text_atomic(Path(path), json.dumps(self.to_dict(), indent=1) + "\n")

    def load(self, path: str | Path) -> None:
        """Replace this model's state with the one saved at ``path``; refuses a corrupt file or
        one saved for other input or action sizes (see ``sgxcs.validate``), naming the path."""
        self.load_dict(validate.read_json(path), source=str(path))

    @classmethod
    def from_file(cls, path: str | Path) -> XCS:
        """A new XCS restored from ``path``."""
        data = validate.read_json(path)
        n_inputs, n_actions, config = validate.xcs_header(data, str(path))
        model = cls(n_inputs, n_actions, config)
        model.load_dict(data, source=str(path))
        return model

    def load_dict(self, data: Any, source: str = "<dict>") -> None:
        """Replace this model's state with ``data`` (as ``to_dict`` gives), checked in full
        first (``sgxcs.validate.xcs_state``): a refused load changes nothing."""
        config, time, rng, rows, uids, next_uid = validate.xcs_state(
            data, self.n_inputs, self.n_actions, source
        )
        population = Population(self.n_inputs, self.n_actions, config.N + self.n_actions + 4)
        for (*fields, rate), uid in zip(rows, uids):
            population.add(*fields, uid=uid, mutation_rate=config.mu if rate is None else rate)
        population.meta[3] = next_uid
        try:
            chosen, pending = validate.xcs_sets(
                data if data["format_version"] > 1 else {}, self.n_inputs, self.n_actions, next_uid
            )
        except KeyError as e:
            raise ValueError(f"{source}: bad chosen/pending action set (no {e})") from None
        except ValueError as e:
            raise ValueError(f"{source}: bad chosen/pending action set ({e})") from e
        self.config = config
        self.time = time
        self.rng = rng
        self.population = population
        self._configure()
        self._chosen, self._pending = chosen, pending
        self._checked = None


__all__ = ["XCS", "Rule", "format_rules", "condition_string", "parse_condition"]
