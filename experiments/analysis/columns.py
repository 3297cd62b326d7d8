"""A run's ``trials.csv`` as numpy columns, read once: what a page (the paper's, a sweep's, the
guidance map's) takes from a run, parsed at C speed.

``experiments.run.trials.read_trials`` (row by row, about 10x slower) stays the reference: a
file the fast path cannot take (a fractional number it parses as float, a malformed line) is
read by it, so the numbers are the same and a malformed file is refused as there, naming its
line and field. Every column is float64 (the test rows of a column are what the figures and
the statistics use); the figures of a run come from ``experiments.run.metrics`` (the one streak,
the one "final").
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.run.metrics import final_of, first_streak
from experiments.run.trials import COLUMNS, read_trials

#: The numbers of a trials.csv row (every column but ``mode``), in the file's order.
NUMBERS = tuple(c for c in COLUMNS if c != "mode")
_HEADER = ",".join(COLUMNS).encode()
_MODE = COLUMNS.index("mode")
#: The mode field as it follows its comma (both words are 7 letters).
_EXPLORE = np.frombuffer(b"explore,", dtype=np.uint8)
_EXPLOIT = np.frombuffer(b"exploit,", dtype=np.uint8)


@dataclass(frozen=True)
class Columns:
    """The columns of one run's trials.csv, one entry per problem, in problem order."""

    problem: np.ndarray  # 0-based problem number
    exploit: np.ndarray  # bool: a test (exploit) problem
    steps: np.ndarray
    reward: np.ndarray
    optimal: np.ndarray
    macro: np.ndarray
    micro: np.ndarray
    signals: np.ndarray  # teacher signals given so far

    def __len__(self) -> int:
        return int(self.problem.size)

    def test(self, name: str) -> np.ndarray:
        """Column ``name`` over the test (exploit) problems, in order."""
        return getattr(self, name)[self.exploit]

    def convergence(self, window: int) -> int | None:
        """``experiments.run.metrics.convergence_problem`` of these rows: the first problem
        (1-based, counting every problem) at which the last ``window`` test problems were all
        optimal; None when that never happened."""
        done = first_streak(self.test("optimal").astype(np.int64).tolist(), window)
        return None if done is None else int(self.test("problem")[done - 1]) + 1

    def final(self, name: str, window: int) -> float | None:
        """``experiments.run.metrics.final``: the mean of ``name`` over the last ``window`` test
        problems; None without test problems."""
        return final_of(self.test(name), window)


def read_columns(path: Path) -> Columns:
    """The columns of the trials.csv at ``path``; a malformed one is refused naming it (and
    the line and field, as ``read_trials`` does)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ValueError(f"{path}: not a readable trials.csv ({e})") from e
    table = _parse(data)
    if table is None:  # not the runner's plain integers: the reference reader says why, or reads it
        return _from_rows(read_trials(path))
    return _columns(table)


def _parse(data: bytes) -> np.ndarray | None:
    """The rows as an (n, 8) float64 array with the mode as 0 (explore) / 1 (exploit), or None
    where the file is not the header and rows of integers the runner writes (or has no row)."""
    end = data.find(b"\n")
    if end < 0 or data[:end] != _HEADER:
        return None
    body = data[end + 1 :]
    if not body.strip():
        return None  # no row: the reference reader refuses it
    words = body.count(b",explore,") + body.count(b",exploit,")
    try:
        table = np.loadtxt(
            io.BytesIO(body.replace(b",explore,", b",0,").replace(b",exploit,", b",1,")),
            delimiter=",", dtype=np.int64, comments=None, ndmin=2,
        )  # fmt: skip
    except ValueError:
        return None
    if table.shape[0] == 0 or table.shape[1] != len(COLUMNS) or words != table.shape[0]:
        return None
    # each row's mode field is one of the words (so none stood for a number elsewhere)
    raw = np.frombuffer(body, dtype=np.uint8)
    commas = np.flatnonzero(raw == ord(","))
    if commas.size != table.shape[0] * (len(COLUMNS) - 1):
        return None
    at = commas[:: len(COLUMNS) - 1][:, None] + np.arange(1, 9)  # "explore," after the comma
    if at[-1, -1] >= raw.size:
        return None
    field = raw[at]
    exploit = (field == _EXPLOIT).all(axis=1)
    if not (exploit | (field == _EXPLORE).all(axis=1)).all():
        return None
    out = table.astype(np.float64)
    out[:, _MODE] = exploit
    return out


def _columns(table: np.ndarray) -> Columns:
    cols = {name: np.ascontiguousarray(table[:, COLUMNS.index(name)]) for name in NUMBERS}
    return Columns(exploit=table[:, _MODE] == 1, **cols)


def _from_rows(rows: list[dict]) -> Columns:
    """Columns of the rows ``read_trials`` parsed (each number as ``float``)."""
    cols = {name: np.array([float(r[name]) for r in rows], dtype=np.float64) for name in NUMBERS}
    exploit = np.array([r["mode"] == "exploit" for r in rows], dtype=bool)
    return Columns(exploit=exploit, **cols)
