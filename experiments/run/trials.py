"""The trials.csv format, writer and reader: one row per problem, ``problem, mode, steps,
reward, optimal, macro, micro, signals`` (``Trial`` is a row as the run produces it)."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

COLUMNS = ("problem", "mode", "steps", "reward", "optimal", "macro", "micro", "signals")


@dataclass(slots=True)
class Trial:
    """One problem's outcome: a row of trials.csv."""

    problem: int
    mode: str
    steps: int
    reward: float
    optimal: int
    macro: int
    micro: int
    signals: int

    def row(self) -> list[Any]:
        reward = self.reward
        return [self.problem, self.mode, self.steps,
                int(reward) if float(reward).is_integer() else reward, self.optimal,
                self.macro, self.micro, self.signals]  # fmt: skip

    def line(self) -> str:
        """The row as a line of trials.csv, as ``csv.writer`` writes it (numbers and a mode
        word need no quoting), in half its time."""
        r = self.reward
        return (f"{self.problem},{self.mode},{self.steps},"
                f"{int(r) if float(r).is_integer() else r},{self.optimal},{self.macro},"
                f"{self.micro},{self.signals}\n")  # fmt: skip

    # read like a row of trials.csv (``read_trials``), so ``experiments.run.metrics`` takes the
    # run's own Trials as they are, without a dict per problem
    def __getitem__(self, key: str) -> Any:
        if key not in COLUMNS:
            raise KeyError(key)
        return getattr(self, key)

    def get(self, key: str, default: Any = None) -> Any:
        return getattr(self, key) if key in COLUMNS else default


def read_trials(path: Path) -> list[dict[str, Any]]:
    """The rows of a trials.csv, with numbers parsed; a malformed file is refused naming it."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: not a readable trials.csv ({e})") from e
    if not rows or list(rows[0]) != list(COLUMNS):
        raise ValueError(f"{path}: not a trials.csv (expected the columns {list(COLUMNS)})")
    for k, r in enumerate(rows, start=2):
        try:
            for key, v in r.items():
                if key != "mode":
                    r[key] = float(v) if "." in v or "e" in v else int(v)
        except (TypeError, ValueError):
            raise ValueError(f"{path}, line {k}: {key}={v!r} is not a number") from None
        if r["mode"] not in ("explore", "exploit"):
            raise ValueError(f"{path}, line {k}: mode={r['mode']!r}; expected explore or exploit")
    return rows
