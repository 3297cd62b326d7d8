"""Algorithm 1 of Najar et al. (2015): the Socially Guided agent that drives a Task Model, a Social
Model and a Contingency Model.

XCS, RBXCS and SGXCS are configurations of this one agent: no social model (or a silent teacher)
gives XCS; a "teacher" whose signal is the task state itself gives RBXCS; a simulated human gives
SGXCS. The agent sees bit vectors only (task states and encoded signals); the environment loop
that calls it lives in ``experiments.run.execute``.

One step of a learning problem is ``step`` (lines 1-13) then ``feedback`` (lines 15-18).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .checks import known_fields
from .contingency import CountContingency
from .guided import READINGS
from .guided_learn import learn_pair
from .protocols import Contingency, Model, Prediction, check_model
from .xcs import XCS

SOCIAL_MODES = ("reward", "qvalue")
BOOTSTRAP_PREDICTIONS = ("confident", "system")
#: The readings of line 11, by name: which actions of the state are bootstrapped. A reading is a
#: function (agent, social state, prediction, values, supported actions) -> the actions' mask;
#: a new one is one function and one entry here (or ``BOOTSTRAP_ACTIONS[name] = f`` from its
#: own module), then ``agent.bootstrap_actions = name`` in a config. Filled at the module's end.
BOOTSTRAP_ACTIONS: dict[str, Callable[..., np.ndarray]] = {}
BOOTSTRAP_GATES = ("none", "reliable")


@dataclass(frozen=True)
class AgentConfig:
    """Choices the paper leaves open, as options.

    social_mode:          "reward": the Social Model learns the immediate task reward of each
                          (signal, action), as in the paper; "qvalue": it learns state-action
                          values, target ``r + γ max_a' Q_S(s'_S, a')`` (the paper's future work).
    bootstrap_prediction: "confident": line 10's ``max_fit_prediction`` (the prediction of the
                          fittest classifier); "system": the fitness-weighted prediction (ablation).
    bootstrap_experience: the social bootstrap (line 11) counts as experience of the Task Model's
                          classifiers (experience + 1, MAM learning rate). Default True: it is an
                          update of their estimates like any other.
    bootstrap_ga:         the social bootstrap may trigger the GA in the bootstrapped action sets.
                          Default False: the GA then runs where XCS runs it (the action set of the
                          action taken), so that SGXCS differs from XCS by the bootstrap alone.
    gamma:                discount of the "qvalue" mode's target (Table 1: 0.7).

    The readings of line 11 (how an immediate social reward becomes a target for a multi-step
    Task Model; the paper is silent), each an option:

    bootstrap_actions:    which actions of the state are bootstrapped. "all": every action the
                          Social Model knows (the paper's lines 9-11, the literal reading);
                          "nonnull": only those whose social prediction is at least
                          ``bootstrap_threshold`` in magnitude (a zero immediate reward says
                          nothing of a multi-step value); "terminal": only actions that have
                          ended a problem from this social state, for which an immediate reward
                          *is* the action's value (XCSLib's multi-step loop uses a raw reward as
                          a target only at the end of a problem).
    bootstrap_threshold:  |prediction| below which "nonnull" skips an action (reward units).
    bootstrap_gate:       "none" (the paper) or "reliable": an action is bootstrapped only when
                          the Social Model stands behind its prediction: experience at least
                          ``gate_experience`` and error at most ``gate_error`` (XCS: of the
                          fittest classifier; a network: samples learned and its loss).
    bootstrap_weight:     the learning rate of a virtual update, as a fraction of a real one's
                          (1: the same; XCS and the Q-table scale their rates by it).
    """

    social_mode: str = "reward"
    bootstrap_prediction: str = "confident"
    bootstrap_experience: bool = True
    bootstrap_ga: bool = False
    gamma: float = 0.7
    bootstrap_actions: str = "all"
    bootstrap_threshold: float = 1.0
    bootstrap_gate: str = "none"
    gate_experience: int = 20
    gate_error: float = 10.0
    bootstrap_weight: float = 1.0

    def __post_init__(self) -> None:
        if self.social_mode not in SOCIAL_MODES:
            raise ValueError(
                f"social_mode={self.social_mode!r}; expected one of {list(SOCIAL_MODES)}"
            )
        if self.bootstrap_prediction not in BOOTSTRAP_PREDICTIONS:
            raise ValueError(
                f"bootstrap_prediction={self.bootstrap_prediction!r}; "
                f"expected one of {list(BOOTSTRAP_PREDICTIONS)}"
            )
        for key, allowed in (("bootstrap_actions", BOOTSTRAP_ACTIONS),
                             ("bootstrap_gate", BOOTSTRAP_GATES)):  # fmt: skip
            if getattr(self, key) not in allowed:
                raise ValueError(f"{key}={getattr(self, key)!r}; expected one of {list(allowed)}")
        for key in ("bootstrap_experience", "bootstrap_ga"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key}={getattr(self, key)!r}; expected true or false")
        for key in ("gamma", "bootstrap_threshold", "gate_error", "bootstrap_weight"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v == v:
                raise ValueError(f"{key}={v!r}; expected a number")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma={self.gamma!r}; expected a discount in [0, 1]")
        if self.bootstrap_threshold < 0 or self.gate_error < 0:
            raise ValueError(
                f"bootstrap_threshold={self.bootstrap_threshold!r}, gate_error="
                f"{self.gate_error!r}: expected numbers >= 0"
            )
        if not 0.0 < self.bootstrap_weight <= 1.0:
            raise ValueError(f"bootstrap_weight={self.bootstrap_weight!r}; expected (0, 1]")
        g = self.gate_experience
        if isinstance(g, bool) or not isinstance(g, int) or g < 0:
            raise ValueError(f"gate_experience={g!r}; expected an integer >= 0")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> AgentConfig:
        known_fields(cls, values, "agent option")
        return cls(**dict(values))


class SociallyGuidedAgent:
    """Task Model + Social Model + Contingency Model, wired as Algorithm 1.

    ``social_model`` and ``contingency`` are both given (SGXCS, RBXCS) or both None (XCS).
    """

    def __init__(
        self,
        task_model: Model,
        social_model: Model | None = None,
        contingency: Contingency | None = None,
        config: AgentConfig | None = None,
    ):
        if (social_model is None) != (contingency is None):
            raise ValueError("social_model and contingency go together: give both or neither")
        check_model(task_model, "task model")
        if social_model is not None:
            check_model(social_model, "social model")
            check_model(contingency, "contingency", Contingency)
        if social_model is not None and social_model.n_actions != task_model.n_actions:
            raise ValueError(
                f"social model has {social_model.n_actions} actions, task model "
                f"{task_model.n_actions}: Algorithm 1 needs one action set A for both"
            )
        self.task_model = task_model
        self.social_model = social_model
        self.contingency = contingency
        self.config = config if config is not None else AgentConfig()
        if self.config.bootstrap_weight != 1.0 and not task_model.weights_targets:
            raise ValueError(
                f"bootstrap_weight={self.config.bootstrap_weight!r}: the task model "
                f"{type(task_model).__name__} weighs no single update (weights_targets is "
                "False); expected 1"
            )
        self._t_state: np.ndarray | None = None
        self._s_state: Any | None = None
        self._action: int | None = None
        #: both models are XCS: lines 8-13 may go in one compiled call (``XCS.act_guided``)
        self._xcs_pair = type(task_model) is XCS and type(social_model) is XCS
        self._no_ends = np.zeros(task_model.n_actions, dtype=bool)
        self.bootstraps = 0  # number of social bootstraps (lines 7-11) so far
        self.bootstrapped_actions = 0  # (state, action) virtual updates made so far
        #: per social state (its bytes), the actions seen to end a problem from it ("terminal"
        #: bootstrap), as a mask over the actions
        self._terminal: dict[bytes, np.ndarray] = {}
        #: (social state, its key in ``_terminal``) once ``_ends`` made the key this step
        self._s_key: tuple[Any, bytes] | None = None
        #: ``_fused``'s reading, made once per config (the config is frozen): (config, reading)
        self._fused_for: tuple[AgentConfig | None, tuple | None] = (None, None)

    @property
    def n_actions(self) -> int:
        return self.task_model.n_actions

    def new_problem(self) -> None:
        """A problem starts (the loop says so before its first step); Algorithm 1 keeps nothing
        per problem. A method that credits the steps of a problem (``sgxcs.told``) forgets them."""

    def hear(self, task_state: np.ndarray, signal: Any) -> None:
        """A late signal credited to the earlier task state it judged (``teacher.delay_credit =
        "state"``): lines 2-4 for that state; the step at hand then goes on without a signal."""
        if self.contingency is not None:
            self.contingency.observe(task_state, signal)

    def knows(self, task_state: np.ndarray) -> bool:
        """Does the contingency model hold a signal for this task state? (for ask-for-help)"""
        return self.contingency is not None and self.contingency.knows(task_state)

    def step(self, task_state: np.ndarray, signal: Any | None, explore: bool, learn: bool) -> int:
        """Lines 1-13: take in the task state and the teacher's signal (or None), update the
        contingency, bootstrap the Task Model from the Social Model, and choose an action.

        A problem that does not learn (a test problem) skips lines 2-11: it only acts.
        """
        self._t_state = task_state  # line 1
        self._s_state = self._s_key = None
        contingency = self.contingency
        if learn and contingency is not None:
            # lines 2-5 with the state's key made once; the exact type: a subclass overriding
            # observe or social_state keeps the general path below
            if type(contingency) is CountContingency:
                self._s_state = contingency.observe_then_state(task_state, signal)
            else:
                if signal is not None:  # lines 2-4
                    contingency.observe(task_state, signal)
                self._s_state = contingency.social_state(task_state)  # line 5
            if self._s_state is not None:  # lines 7-11
                fused = self._fused()
                if fused is not None:  # lines 8-13 in one compiled call (XCS and XCS)
                    done = self.task_model.act_guided(
                        task_state, explore, self.social_model, self._s_state,
                        self._ends(self._s_state), fused,
                    )  # fmt: skip
                    if done is not None:
                        self._action, n = done
                        if n:
                            self.bootstraps += 1
                            self.bootstrapped_actions += n
                        return self._action
                self._bootstrap(task_state, self._s_state)
        self._action = self.task_model.act(task_state, explore)  # line 13
        return self._action

    def _fused(self) -> tuple | None:
        """The reading in force as ``XCS.act_guided`` takes it, when the Task Model and the
        Social Model are both XCS and the reading is a built-in one; else None (the general
        path, which gives the same result)."""
        c = self.config
        made_for, boot = self._fused_for
        if made_for is not c:
            boot = None
            if c.bootstrap_actions in READINGS:
                boot = (c.bootstrap_prediction == "confident", READINGS[c.bootstrap_actions],
                        float(c.bootstrap_threshold), c.bootstrap_gate == "reliable",
                        float(c.gate_experience), float(c.gate_error),
                        bool(c.bootstrap_experience), bool(c.bootstrap_ga),
                        float(c.bootstrap_weight))  # fmt: skip
            self._fused_for = (c, boot)
        if (
            boot is not None
            and self._xcs_pair
            and BOOTSTRAP_ACTIONS.get(c.bootstrap_actions) is _BUILT_IN[c.bootstrap_actions]
        ):
            return boot
        return None

    def _ends(self, s_state: Any) -> np.ndarray:
        """The actions seen to end a problem from ``s_state`` (the "terminal" reading's mask)."""
        key = s_state.tobytes() if type(s_state) is np.ndarray else _key(s_state)
        self._s_key = (s_state, key)
        ends = self._terminal.get(key)
        return ends if ends is not None else self._no_ends

    def _bootstrap(self, task_state: np.ndarray, s_state: Any) -> None:
        """Lines 8-11: the social predictions become targets for the Task Model, for the
        actions the reading in force selects (``bootstrap_actions``, ``bootstrap_gate``)."""
        c = self.config
        social_pred = self.social_model.predict(s_state)  # line 8
        values = social_pred.confident if c.bootstrap_prediction == "confident" else (
            social_pred.system
        )  # fmt: skip
        mask = self._bootstrap_mask(s_state, social_pred, values)
        n = int(np.count_nonzero(mask))
        if not n:
            return
        # lines 9-11: learn_target of every action in the mask (Model.learn_targets)
        self.task_model.learn_targets(task_state, values, mask, experience=c.bootstrap_experience,
                                      ga=c.bootstrap_ga, weight=c.bootstrap_weight)  # fmt: skip
        self.bootstraps += 1
        self.bootstrapped_actions += n

    def _bootstrap_mask(self, s_state: Any, pred: Prediction, values: np.ndarray) -> np.ndarray:
        """The actions to bootstrap: supported ones, filtered by the reading in force."""
        c = self.config
        support = pred.support
        mask = support.copy() if type(support) is np.ndarray and support.dtype == bool else (
            np.array(support, dtype=bool)
        )  # fmt: skip
        mask = BOOTSTRAP_ACTIONS[c.bootstrap_actions](self, s_state, pred, values, mask)
        if c.bootstrap_gate == "reliable":
            if pred.experience is None or pred.error is None:
                raise ValueError(
                    "bootstrap_gate='reliable' needs a Social Model whose predictions carry "
                    f"experience and error; {type(self.social_model).__name__} gives none"
                )
            mask &= (pred.experience >= c.gate_experience) & (pred.error <= c.gate_error)
        return mask

    def feedback(
        self,
        reward: float,
        next_task_state: np.ndarray | None,
        done: bool,
        learn: bool,
        *,
        ga: bool = True,
    ) -> None:
        """Lines 14-18: the task reward updates the Task Model and, where the contingency gave
        a social state, the Social Model. ``ga``: the Task Model's GA may run (False: the
        update-only learning of exploit problems)."""
        if self._action is None:
            raise RuntimeError("feedback() before step()")
        if learn:  # line 15
            s_state = self._s_state
            if s_state is not None and self._xcs_pair and (
                done or self.config.social_mode == "reward"
            ):  # lines 15-18 with one set of checks (XCS and XCS, a single-step social update)
                learn_pair(self.task_model, self.social_model, self._t_state, self._action,
                           reward, next_task_state, done, s_state, ga=ga)  # fmt: skip
                if done:
                    self._ended(s_state)
                self._action = None
                return
            self.task_model.learn(self._t_state, self._action, reward, next_task_state, done,
                                  ga=ga)  # fmt: skip
            if self._s_state is not None:  # lines 17-18
                if done:
                    self._ended(self._s_state)
                if self.config.social_mode == "reward" or done:
                    # single-step: the social model predicts the immediate reward (the paper)
                    self.social_model.learn(self._s_state, self._action, reward, None, True)
                else:
                    self._learn_social(reward, next_task_state)
        self._action = None

    def _ended(self, s_state: Any) -> None:
        """The action taken ended a problem from ``s_state`` (the "terminal" reading's table)."""
        made = self._s_key
        key = made[1] if made is not None and made[0] is s_state else _key(s_state)
        ends = self._terminal.get(key)
        if ends is None:
            ends = self._terminal[key] = np.zeros(self.n_actions, dtype=bool)
        ends[self._action] = True

    def _learn_social(self, reward: float, next_task_state: np.ndarray) -> None:
        """Line 18 in the "qvalue" mode before the end of a problem (``feedback`` makes the
        single-step update of the "reward" mode, and of any last step, itself)."""
        # r + γ max_a' Q_S(s'_S, a'), where s'_S is the contingency's signal for the next task
        # state; where it knows none, the Task Model's value of that state stands in.
        next_s = self.contingency.social_state(next_task_state)
        if next_s is not None:
            value = self.social_model.predict(next_s).max_value()
        else:
            value = self.task_model.predict(next_task_state).max_value()
        self.social_model.learn_target(
            self._s_state, self._action, reward + self.config.gamma * value,
            experience=True, ga=True,
        )  # fmt: skip


def _key(s_state: Any) -> bytes:
    """A social state's key in the "terminal" reading's table: the bytes of its array."""
    return s_state.tobytes() if type(s_state) is np.ndarray else np.asarray(s_state).tobytes()


def _all(
    agent: SociallyGuidedAgent, s_state: Any, pred: Prediction, values: np.ndarray, mask: np.ndarray
) -> np.ndarray:
    """The reading "all": every supported action (the paper's literal reading)."""
    return mask


def _nonnull(
    agent: SociallyGuidedAgent, s_state: Any, pred: Prediction, values: np.ndarray, mask: np.ndarray
) -> np.ndarray:
    """The reading "nonnull": the actions whose social value is at least ``bootstrap_threshold``."""
    return mask & (np.abs(values) >= agent.config.bootstrap_threshold)


def _terminal(
    agent: SociallyGuidedAgent, s_state: Any, pred: Prediction, values: np.ndarray, mask: np.ndarray
) -> np.ndarray:
    """The reading "terminal": the actions that have ended a problem from this signal."""
    return mask & agent._ends(s_state)


BOOTSTRAP_ACTIONS.update(all=_all, nonnull=_nonnull, terminal=_terminal)
#: The built-in readings, which ``sgxcs.guided`` compiles (a reading registered over one of
#: these names goes the general way).
_BUILT_IN = dict(BOOTSTRAP_ACTIONS)
