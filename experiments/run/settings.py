"""``[run]``'s typed owner: ``RunSettings``, a frozen dataclass like ``sgxcs.config.XCSConfig``.

A config's ``[run]`` table stays a plain table (it is what summaries and manifests record, key
for key); ``RunSettings.from_dict`` checks it, refusing an unknown key, a value of the wrong
type or out of range by name, and gives the loop and the analysis typed fields.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: What exploit (test) problems learn. "none": nothing (Wilson 1995; Butz & Wilson 2001's
#: single-step tests; the paper's test problems); "update": the Task Model's [A] is updated but
#: the GA does not run (XCSJava's and xcsf's multi-step test trials, XCSLib's "update during
#: test"); "full": they learn as learning problems do, GA included. true/false mean "full"/"none".
EXPLOIT_LEARNING = ("none", "update", "full")
#: How learning (explore) problems choose actions. "random": every action uniformly at random
#: among the supported ones (Wilson 1995, Butz & Wilson 2001); "epsilon_greedy": each step random
#: with probability ``epsilon``, else greedy (Sutton & Barto); "biased": each learning problem is
#: a random-action problem with probability ``p_explore``, else a greedy one that still learns
#: (explore and exploit mixed by chance instead of by the alternation alone). Every strategy
#: works for every task model: the runner decides per step whether ``act`` explores.
EXPLORATION = ("random", "epsilon_greedy", "biased")
HEADLINES = ("mux", "maze", "convergence")

#: The types each key of ``[run]`` takes (as TOML gives them).
RUN_KEYS: dict[str, tuple[type, ...]] = {
    "env": (str,),
    "problems": (int,),
    "headline": (str,),
    "window": (int,),
    "exploit_learning": (str, bool),
    "exploration": (str,),
    "epsilon": (float, int),
    "p_explore": (float, int),
    "name": (str,),
    "teaching_every": (int,),
}


@dataclass(frozen=True)
class RunSettings:
    """The ``[run]`` section: what env, how many problems, and how they are done and judged.

    env:              a registered gymnasium id (checked when the run is built).
    problems:         total problems, learning and test problems alternating, learning first.
    headline:         the summary's figures: ``mux``, ``maze`` or ``convergence``.
    window:           the convergence window: test problems in a row all optimal; also the
                      span of a run's "final" figures (``experiments.run.metrics.final``).
    exploit_learning: what test problems learn (``EXPLOIT_LEARNING``).
    exploration:      how learning problems choose actions (``EXPLORATION``).
    epsilon:          the per-step exploration probability of ``epsilon_greedy``.
    p_explore:        the per-problem exploration probability of ``biased``.
    name:             the run's folder name (``results/NAME/seedS``).
    teaching_every:   problems between two probes of the metrics of teaching of a guided run
                      (``experiments.run.teaching``; 0: none). Not filled into a resolved
                      config when absent, so the configs of earlier runs stay what they were.
    """

    env: str
    problems: int
    headline: str = "convergence"
    window: int = 500
    exploit_learning: str = "none"
    exploration: str = "random"
    epsilon: float = 0.1
    p_explore: float = 0.5
    name: str = "run"
    teaching_every: int = 100

    def __post_init__(self) -> None:
        for key, value in dataclasses.asdict(self).items():
            _typed(key, value)
        if self.problems < 1:
            raise ValueError(f"run.problems={self.problems}: expected a positive number")
        if self.teaching_every < 0:
            raise ValueError(f"run.teaching_every={self.teaching_every}: expected an integer >= 0 "
                             "(0: no probes)")  # fmt: skip
        if self.window < 1:
            raise ValueError(f"run.window={self.window}: expected a positive number")
        if self.exploit_learning not in EXPLOIT_LEARNING:
            raise ValueError(
                f"run.exploit_learning={self.exploit_learning!r}: expected one of "
                f"{list(EXPLOIT_LEARNING)}"
            )
        if self.exploration not in EXPLORATION:
            raise ValueError(
                f"run.exploration={self.exploration!r}: expected one of {list(EXPLORATION)}"
            )
        for key in ("epsilon", "p_explore"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise ValueError(f"run.{key}={getattr(self, key)!r}: expected a probability in "
                                 "[0, 1]")  # fmt: skip
        name = self.name
        if not name or name.startswith(".") or "/" in name or "\0" in name:
            raise ValueError(
                f"run.name={name!r}: expected a plain folder name (results/NAME/seedS)"
            )
        if self.headline not in HEADLINES:
            raise ValueError(f"run.headline={self.headline!r}: expected one of {list(HEADLINES)}")

    @classmethod
    def from_dict(cls, run: Mapping[str, Any]) -> RunSettings:
        """The settings of a ``[run]`` table: unknown keys, wrong types and missing essentials
        refused by name (in that order), ``exploit_learning`` true/false read as full/none."""
        for key, value in run.items():
            if key not in RUN_KEYS:
                raise ValueError(f"unknown key run.{key}; expected some of {sorted(RUN_KEYS)}")
            _typed(key, value)
        for key in ("env", "problems"):
            if key not in run:
                raise ValueError(f"config has no run.{key}")
        values = dict(run)
        learning = values.get("exploit_learning")
        if isinstance(learning, bool):
            values["exploit_learning"] = "full" if learning else "none"
        return cls(**values)


def _typed(key: str, value: Any) -> None:
    """Refuse a ``[run]`` value of a type its key does not take (a bool is no number)."""
    types = RUN_KEYS[key]
    if not isinstance(value, types) or (bool not in types and isinstance(value, bool)):
        names = " or ".join(t.__name__ for t in types)
        raise ValueError(f"run.{key}={value!r}: expected {names}")


#: The defaults a resolved config's ``[run]`` is filled with, in this order (``name`` is the
#: config file's stem, set by ``config.load``).
RUN_DEFAULTS: dict[str, Any] = {
    f.name: f.default
    for f in dataclasses.fields(RunSettings)
    if f.default is not dataclasses.MISSING and f.name not in ("name", "teaching_every")
}
