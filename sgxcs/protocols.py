"""The protocols every model of the SGXCS loop implements, and the Prediction record they share.

Algorithm 1 of Najar et al. (2015) needs, per state, the system prediction of each action, the
*confident* prediction (XCS: the prediction of the fittest classifier of the action's set) and a way
to move one (state, action) estimate toward a given target (the social bootstrap, lines 7-11).
"""

from __future__ import annotations

import json
from abc import abstractmethod
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Prediction:
    """Per-action predictions of a model for one state.

    system:     the model's value estimate per action (XCS: fitness-weighted mean prediction).
    confident:  the estimate to trust for bootstrapping (XCS: prediction of the fittest classifier
                of that action in the match set, the paper's ``max_fit_prediction``).
    support:    True where the model has any knowledge of the action (XCS: a matching classifier).
    experience: how much learning stands behind ``confident`` (XCS: the fittest classifier's
                experience; a network: samples learned), or None when the model cannot say.
    error:      the expected absolute error of ``confident`` (XCS: the fittest classifier's ε; a
                network: the root of its recent training loss), or None. With ``experience`` it
                is what an agent may gate a bootstrap on (``AgentConfig.bootstrap_gate``).
    """

    system: np.ndarray
    confident: np.ndarray
    support: np.ndarray
    experience: np.ndarray | None = None
    error: np.ndarray | None = None

    @property
    def n_actions(self) -> int:
        return int(self.system.shape[0])

    def best_action(self) -> int:
        """The supported action of highest system prediction (the first on ties)."""
        values = np.where(self.support, self.system, -np.inf)
        return int(np.argmax(values))

    def max_value(self) -> float:
        """Highest system prediction over supported actions (0.0 when nothing is supported)."""
        if not self.support.any():
            return 0.0
        return float(np.max(self.system[self.support]))


def td_target(
    reward: float, done: bool, next_state: Any, gamma: float, value_of: Callable[[Any], float]
) -> float:
    """The one-step TD target of ``Model.learn``: ``reward`` at the end of a problem, else
    ``reward + gamma * value_of(next_state)`` (the model's max over actions in the next state)."""
    if done:
        return reward
    if next_state is None:
        raise ValueError("next_state is None for a step that is not done")
    return reward + gamma * value_of(next_state)


@runtime_checkable
class Model(Protocol):
    """Anything the SGXCS loop can drive as a Task Model or a Social Model (XCS, DQN, MLP, ...).

    One class declares every capability the agent, the runner and the teaching page use, so a
    model is never probed for one (``getattr``/``hasattr``). It is a Protocol, so any class with
    these members is a Model to a type checker (and to ``isinstance``, which the agent asks once,
    when it is built); a model that subclasses it explicitly (PEP 544) inherits the defaults
    below and must write only the abstract core: ``predict``, ``act``, ``learn``,
    ``learn_target``, ``size`` (and set ``n_actions``). A Protocol with defaults rather than a
    plain base class: one place states each capability and its default, and a class that cannot
    inherit (a wrapper, a compiled type) is still a Model when it has every member.

    Capabilities with a default: ``learn_targets`` (a loop of ``learn_target``),
    ``weights_targets`` (False: ``learn_target`` takes ``weight`` 1 only), ``micro_size`` and
    ``sizes`` (what the runner records every problem), ``capacity`` (None: unbounded),
    ``rules`` (none to show), and saving: ``save_suffix`` (None: the runner saves no file),
    ``to_dict``, ``save`` (``to_dict`` as JSON, atomically) and ``load`` (refused).
    """

    n_actions: int

    # -- the core every model writes --------------------------------------------------------
    @abstractmethod
    def predict(self, state: np.ndarray) -> Prediction:
        """Predictions for every action in ``state``, from what the model knows now: a query
        that changes nothing (the XCS does not cover here; an action no classifier advocates
        has no support)."""
        ...

    @abstractmethod
    def act(self, state: np.ndarray, explore: bool) -> int:
        """Choose an action: at random among supported ones when exploring, greedily otherwise
        (a model may create knowledge here, e.g. XCS covering)."""
        ...

    @abstractmethod
    def learn(
        self,
        state: np.ndarray,
        action: int,
        reward: float,
        next_state: np.ndarray | None,
        done: bool,
        *,
        ga: bool = True,
    ) -> None:
        """Learn from one environment transition (TD target ``reward + gamma * max Q(next)``).

        ``ga``: structural learning may run (XCS: the GA); False is the update-only learning of
        exploit problems (xcsf, XCSLib's "update during test"). Models without it ignore it."""
        ...

    @abstractmethod
    def learn_target(
        self,
        state: np.ndarray,
        action: int,
        target: float,
        *,
        experience: bool = True,
        ga: bool = False,
        weight: float = 1.0,
    ) -> None:
        """Move the estimate of (state, action) toward ``target`` (Algorithm 1, line 11).

        ``experience``: the update counts as experience; ``ga``: it may trigger the model's
        structural learning (XCS: the GA). Models for which these mean nothing ignore them.
        ``weight``: the update's learning rate as a fraction of a real one's; a model whose
        ``weights_targets`` is False refuses any weight but 1 (ValueError)."""
        ...

    @abstractmethod
    def size(self) -> int:
        """Size of the model (XCS: number of macro-classifiers; networks: parameters)."""
        ...

    # -- capabilities with a default --------------------------------------------------------
    #: ``learn_target`` honours a ``weight`` below 1 (the agent's ``bootstrap_weight``).
    weights_targets: bool = False

    def learn_targets(
        self,
        state: np.ndarray,
        targets: np.ndarray,
        mask: np.ndarray,
        *,
        experience: bool = True,
        ga: bool = False,
        weight: float = 1.0,
    ) -> None:
        """``learn_target(state, a, targets[a])`` for every action with ``mask[a]``, in action
        order (the agent's bootstrap; a model may do it in one call, with the same result)."""
        for a in range(self.n_actions):
            if mask[a]:
                self.learn_target(state, a, float(targets[a]), experience=experience, ga=ga,
                                  weight=weight)  # fmt: skip

    def micro_size(self) -> int:
        """Size counted in the model's smallest units (XCS: micro-classifiers); ``size()``."""
        return self.size()

    def sizes(self) -> tuple[int, int]:
        """(``size()``, ``micro_size()``): what the runner records for every problem."""
        return int(self.size()), int(self.micro_size())

    @property
    def capacity(self) -> int | None:
        """The most the model may hold (XCS: N, micro-classifiers), or None when unbounded."""
        return None

    def rules(self) -> list[Any]:
        """Readable rules, most numerous first (XCS: ``sgxcs.rules.Rule``); none by default."""
        return []

    #: suffix of the file ``save`` writes (``.json``, ``.pt``); None: nothing to save, so the
    #: runner writes no model file for it.
    save_suffix: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The model's whole state as JSON-ready data (what the default ``save`` writes)."""
        raise NotImplementedError(f"{type(self).__name__} has no to_dict()")

    def save(self, path: str | Path) -> None:
        """Write the whole model to ``path`` atomically (a temporary file, then a rename); by
        default ``to_dict()`` as JSON."""
        from .files import write_text_atomic

        write_text_atomic(Path(path), json.dumps(self.to_dict()) + "\n")

    def load(self, path: str | Path) -> None:
        """Restore the model saved at ``path``; refuse a corrupt or mismatched file."""
        raise NotImplementedError(f"{type(self).__name__} cannot load a saved model")


def check_model(model: Any, role: str, protocol: type | None = None) -> None:
    """Refuse, naming the members it lacks, an object that is not a :class:`Model` (or
    ``protocol``, e.g. :class:`Contingency`): the agent asks once, when it is built, so that no
    seam probes a model afterwards."""
    protocol = Model if protocol is None else protocol
    if not isinstance(model, protocol):
        members = {n for n in vars(protocol) if not n.startswith("_")} | set(
            getattr(protocol, "__annotations__", {})
        )
        missing = sorted(m for m in members if not hasattr(model, m))
        raise ValueError(
            f"{role} {type(model).__name__} is not an sgxcs {protocol.__name__} (it lacks "
            f"{missing}); subclass sgxcs.protocols.{protocol.__name__} to inherit the defaults"
        )


@runtime_checkable
class Contingency(Protocol):
    """P(signal | task state): remembers which teaching signal goes with which task state.

    As with :class:`Model`, a class that subclasses it inherits the default ``to_dict``."""

    @abstractmethod
    def observe(self, task_state: np.ndarray, signal: Hashable) -> None:
        """Record that ``signal`` was given in ``task_state`` (Algorithm 1, line 4)."""
        ...

    @abstractmethod
    def social_state(self, task_state: np.ndarray) -> Any | None:
        """The most likely signal for ``task_state``, or None when nothing is known (line 5)."""
        ...

    @abstractmethod
    def knows(self, task_state: np.ndarray) -> bool:
        """Would ``social_state`` give a signal for ``task_state``? (the robot asks for help
        where it does not). A contingency may answer without computing the signal."""
        ...

    def to_dict(self) -> dict[str, Any] | None:
        """What the contingency knows as JSON-ready data (the runner's ``contingency.json``,
        the page's table when its ``format`` is ``sgxcs.contingency``), or None: nothing to
        show or save (the default)."""
        return None

