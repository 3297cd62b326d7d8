"""A run's ``trials.csv`` as numpy columns, read once: what a page (the paper's, a sweep's, the
guidance map's) takes from a run, parsed at C speed.

``experiments.run.trials.read_trials`` (row by row, about 10x slower) stays the reference: a
file the fast path cannot take (a fractional number it parses as float, a malformed line) is
read by it, so the numbers are the same and a malformed file is refused as there, naming its
line and field. The fast path is two: rows exactly as the runner writes them (each field an
optional ``-`` and 1-18 digits, or the mode word; every line ended by ``\n``) are read by one
compiled pass (``_strict_rows``: 1.7-2.6 ms for a 20000-row file, numpy's ``loadtxt`` 16-19
ms); any other body goes to ``loadtxt`` as before (``_loadtxt``). Every column is float64 (the
test rows of a column are what the figures and the statistics use); the figures of a run come
from ``experiments.run.metrics`` (the one streak, the one "final").
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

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


@njit(cache=True)
def _word_at(raw: np.ndarray, i: int, word: np.ndarray) -> bool:
    """Do the bytes of ``raw`` from ``i`` on spell ``word``?"""
    for k in range(word.size):
        if raw[i + k] != word[k]:
            return False
    return True


@njit(cache=True)
def _strict_rows(raw: np.ndarray, ncols: int, mode: int, explore: np.ndarray,
                 exploit: np.ndarray) -> tuple[np.ndarray, bool]:  # fmt: skip
    """The rows of ``raw`` (a body's bytes) as an (n, ncols) float64 array, column ``mode`` the
    word ``explore`` (0) or ``exploit`` (1), every other field an optional ``-`` and 1-18
    digits, fields split by ``,`` and each row ended by ``\n``; (empty, False) at the first
    byte out of that form (``loadtxt`` then reads the file, or refuses it)."""
    n = raw.size
    rows = 0
    for i in range(n):
        if raw[i] == 10:
            rows += 1
    out = np.empty((rows, ncols), np.float64)
    bad = (out[:0], False)
    if n == 0 or raw[n - 1] != 10:
        return bad
    r = c = i = 0
    width = explore.size
    while i < n:
        if c == mode:  # the mode word, then its separator
            if i + width >= n:
                return bad
            if _word_at(raw, i, explore):
                out[r, c] = 0
            elif _word_at(raw, i, exploit):
                out[r, c] = 1
            else:
                return bad
            i += width
        else:
            negative = raw[i] == 45
            if negative:
                i += 1
            v = 0
            digits = 0
            while i < n and 48 <= raw[i] <= 57:
                v = v * 10 + (raw[i] - 48)
                digits += 1
                i += 1
            if digits == 0 or digits > 18:
                return bad
            out[r, c] = -v if negative else v
        if i >= n:
            return bad
        c += 1
        if raw[i] == 44 and c < ncols:
            i += 1
        elif raw[i] == 10 and c == ncols:
            i += 1
            r += 1
            c = 0
        else:
            return bad
    return out, True


#: The mode words, bare, for ``_strict_rows``.
_WORDS = (np.frombuffer(b"explore", dtype=np.uint8), np.frombuffer(b"exploit", dtype=np.uint8))


def load_compiled() -> None:
    """Load ``_strict_rows`` from numba's cache now (the first compiled call of a process also
    starts numba's machinery: ~0.4 s, CPU), e.g. while a study's last runs compute."""
    _strict_rows(np.frombuffer(b"0,explore,0,0,0,0,0,0\n", dtype=np.uint8), len(COLUMNS),
                 _MODE, *_WORDS)  # fmt: skip


def _parse(data: bytes) -> np.ndarray | None:
    """The rows as an (n, 8) float64 array with the mode as 0 (explore) / 1 (exploit), or None
    where the file is not the header and rows of integers the runner writes (or has no row)."""
    end = data.find(b"\n")
    if end < 0 or data[:end] != _HEADER:
        return None
    body = data[end + 1 :]
    if not body.strip():
        return None  # no row: the reference reader refuses it
    table, ok = _strict_rows(np.frombuffer(body, dtype=np.uint8), len(COLUMNS), _MODE, *_WORDS)
    if ok:
        return table
    return _loadtxt(body)


def _loadtxt(body: bytes) -> np.ndarray | None:
    """``_parse`` through numpy's ``loadtxt``: a body ``_strict_rows`` did not take (a ``+``, a
    space, a ``\r``, a last line without its end, ...), read as before or refused (None)."""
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
