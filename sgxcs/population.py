"""The population [P] as a struct of arrays, and the compiled routines that read and reshape it.

Row i of every array is one macro-classifier. Conditions are ternary over bit strings, stored as
int8 with 0, 1 and ``DONT_CARE`` (2, printed '#'). Rows ``0 .. n_macro-1`` are live; removing a row
moves the last live row into its place, so the live rows stay contiguous.

The compiled routines take the population as one named tuple of its columns (``Population.arrays``,
a ``Columns``), so they read ``P.pred`` or ``P.num`` by name. ``meta`` holds ``[n_macro, n_micro,
version, next_uid, set_version, set_size]``: ``version`` grows whenever rows are added, removed or
moved (row index sets such as [M] are stale after that), and every macro-classifier gets a unique
id ``uid`` when it is created, so a set kept across steps (the previous action set [A]-1) can
follow its members through deletions and moves; the last two belong to the action set
remembered last (``remember_set``, ``member_rows``).

Every change of version is logged in ``book``, a ring over the last ``capacity`` versions: the row
a removal emptied, the row that moved into its place and the uid it took away. Rows of a set
formed at some version are brought up to date from that log (``follow``), so the remembered
action set stays usable after rows moved, without a search of the population by uid
(``rows_of``). ``book`` also holds the remembered set: its rows (-1 once removed) and uids.

Matching reads a packed copy of the conditions kept beside them: per 64 inputs, a ``care`` word
(1 where the allele is specific) and a ``value`` word (the specific bits), so a row matches x when
``(x ^ value) & care == 0`` for every word. ``append`` and ``remove`` keep the copy in step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .config import XCSConfig

DONT_CARE = 2
META_MACRO, META_MICRO, META_VERSION, META_NEXT_UID = 0, 1, 2, 3
#: ``meta`` slots of the remembered action set (``remember_set``): the version its rows are
#: brought up to (-1: no set remembered), and its size.
META_SET_VERSION, META_SET_SIZE = 4, 5
#: The rows of ``Population.floats`` and ``Population.ints`` (see ``columns``); ``ints`` ends
#: with the rows of ``book``.
FLOAT_COLUMNS = ("pred", "err", "fit", "aset", "mu")
INT_COLUMNS = ("act", "exp", "ts", "num", "uid")
#: The rows of ``book``: the remembered set's rows and uids; per version (at version % capacity),
#: the row a removal emptied (-1: an append), the row moved into it (-1: none), the uid removed.
BOOK_ROWS = ("set_rows", "set_uids", "log_row", "log_moved", "log_uid")
SET_ROWS, SET_UIDS, LOG_ROW, LOG_MOVED, LOG_UID = range(len(BOOK_ROWS))


class Columns(NamedTuple):
    """The population's columns, the one argument every compiled routine takes as ``P``.

    Each routine that allocates or calls another one names the columns it reads first and uses
    only those after: numba then counts references to those arrays alone, not to all of ``P``'s
    (a reference count is an atomic operation, and a call holding ``P`` costs 30 of them)."""

    cond: np.ndarray  # int8 [capacity, n_inputs]: 0, 1 or DONT_CARE
    act: np.ndarray  # int64: action
    pred: np.ndarray  # float64: prediction p
    err: np.ndarray  # float64: prediction error ε
    fit: np.ndarray  # float64: fitness F (of the macro-classifier)
    aset: np.ndarray  # float64: action-set size estimate as
    exp: np.ndarray  # int64: experience
    ts: np.ndarray  # int64: time stamp of the last GA in an action set holding it
    num: np.ndarray  # int64: numerosity
    meta: np.ndarray  # int64 [6]: n_macro, n_micro, version, next_uid, set_version, set_size
    care: np.ndarray  # uint64 [capacity, words]: 1 where the allele is specific
    value: np.ndarray  # uint64 [capacity, words]: the specific bits
    uid: np.ndarray  # int64: unique id of the macro-classifier
    mu: np.ndarray  # float64: mutation rate μ it was born with; its GA children inherit it
    book: np.ndarray  # int64 [BOOK_ROWS, capacity]: remembered set and log of moves (no column)


class Population:
    """The classifiers of one XCS: condition, action, prediction p, error ε, fitness F,
    action-set size estimate as, experience exp, time stamp ts, numerosity num, and the mutation
    rate μ its children are born with (the config's μ unless ``self_adaptive_mutation``)."""

    def __init__(self, n_inputs: int, n_actions: int, capacity: int):
        self.n_inputs = int(n_inputs)
        self.n_actions = int(n_actions)
        self.capacity = int(capacity)
        self.cond = np.zeros((capacity, n_inputs), dtype=np.int8)
        # the numeric columns live in two blocks, one row each, so that a call into compiled
        # code unboxes 6 arrays instead of 14 (~150 ns each)
        self.floats = np.zeros((len(FLOAT_COLUMNS), capacity), dtype=np.float64)
        self.ints = np.zeros((len(INT_COLUMNS) + len(BOOK_ROWS), capacity), dtype=np.int64)
        self.pred, self.err, self.fit, self.aset, self.mu = self.floats
        self.act, self.exp, self.ts, self.num, self.uid = self.ints[: len(INT_COLUMNS)]
        self.book = self.ints[len(INT_COLUMNS) :]
        self.meta = np.zeros(6, dtype=np.int64)
        self.meta[META_SET_VERSION] = -1  # no set remembered
        words = (n_inputs + 63) // 64
        self.care = np.zeros((capacity, words), dtype=np.uint64)
        self.value = np.zeros((capacity, words), dtype=np.uint64)
        self.arrays = Columns(
            self.cond, self.act, self.pred, self.err, self.fit, self.aset,
            self.exp, self.ts, self.num, self.meta, self.care, self.value, self.uid, self.mu,
            self.book,
        )  # fmt: skip
        #: The blocks as a plain tuple: what Python passes to the compiled entry points (numba
        #: types a named tuple argument through a slow path, ~3 µs more per call), which name
        #: the columns again with ``columns``.
        self.packed = (self.cond, self.floats, self.ints, self.meta, self.care, self.value)

    @property
    def n_macro(self) -> int:
        return int(self.meta[META_MACRO])

    @property
    def n_micro(self) -> int:
        return int(self.meta[META_MICRO])

    @property
    def version(self) -> int:
        return int(self.meta[META_VERSION])

    def rows_of(self, uids: np.ndarray) -> np.ndarray:
        """The rows now holding the classifiers ``uids`` (those still alive), in row order."""
        return rows_of(self.arrays, np.asarray(uids, dtype=np.int64))

    def add(
        self, condition: np.ndarray, action: int, prediction: float, error: float,
        fitness: float, aset: float = 1.0, experience: int = 0, timestamp: int = 0,
        numerosity: int = 1, uid: int | None = None, mutation_rate: float = XCSConfig.mu,
    ) -> int:  # fmt: skip
        """Append one macro-classifier as it is (no merging); returns its row. ``uid``: its id
        (a restored classifier keeps its own; ids must be unique); None: the next free id.
        ``mutation_rate``: its μ (default: the default config's)."""
        if self.n_macro >= self.capacity:
            raise RuntimeError(f"population capacity {self.capacity} exceeded")
        cond = np.asarray(condition, dtype=np.int8)
        if cond.shape != (self.n_inputs,):
            raise ValueError(f"condition of shape {cond.shape}; expected ({self.n_inputs},)")
        next_uid = int(self.meta[META_NEXT_UID])
        row = int(
            append(self.arrays, cond, int(action), float(prediction), float(error),
                   float(fitness), float(aset), int(experience), int(timestamp),
                   int(numerosity), float(mutation_rate))
        )  # fmt: skip
        if uid is not None:
            self.uid[row] = int(uid)
            self.meta[META_NEXT_UID] = max(next_uid, int(uid) + 1)
        return row


@njit(cache=True)
def columns(T) -> Columns:
    """The named columns of a plain tuple ``Population.packed`` (inside compiled code): views
    of its rows of floats (``FLOAT_COLUMNS``) and of ints (``INT_COLUMNS``, then ``book``)."""
    cond, f, i, meta, care, value = T
    return Columns(cond, i[0], f[0], f[1], f[2], f[3], i[1], i[2], i[3], meta, care, value, i[4],
                   f[4], i[5:])  # fmt: skip


@njit(cache=True)
def input_word(x: np.ndarray, w: int) -> np.uint64:
    """Word w of x packed: input j at bit j % 64 of word j // 64."""
    out = np.uint64(0)
    for j in range(w << 6, min((w + 1) << 6, x.shape[0])):
        if x[j] == 1:
            out |= np.uint64(1) << np.uint64(j & 63)
    return out


@njit(cache=True)
def pack_input(x: np.ndarray, words: int) -> np.ndarray:
    """x as 64-bit words, input j at bit j % 64 of word j // 64."""
    out = np.zeros(words, dtype=np.uint64)
    for w in range(words):
        out[w] = input_word(x, w)
    return out


@njit(cache=True)
def condition_words(cond_row: np.ndarray, w: int) -> tuple[np.uint64, np.uint64]:
    """Word w of a condition packed: its ``care`` bits (specific alleles) and ``value`` bits."""
    care = np.uint64(0)
    value = np.uint64(0)
    for j in range(w << 6, min((w + 1) << 6, cond_row.shape[0])):
        c = cond_row[j]
        if c != DONT_CARE:
            bit = np.uint64(1) << np.uint64(j & 63)
            care |= bit
            if c == 1:
                value |= bit
    return care, value


@njit(cache=True)
def match_set(P, x: np.ndarray) -> np.ndarray:
    """[M]: the rows whose condition matches x, in row order."""
    n = P.meta[META_MACRO]
    care, value = P.care, P.value
    words = care.shape[1]
    out = np.empty(n, dtype=np.int64)
    k = 0
    if words == 1:
        x0 = input_word(x, 0)
        for i in range(n):
            if not ((x0 ^ value[i, 0]) & care[i, 0]):
                out[k] = i
                k += 1
        return out[:k]
    xw = pack_input(x, words)
    for i in range(n):
        hit = True
        for w in range(words):
            if (xw[w] ^ value[i, w]) & care[i, w]:
                hit = False
                break
        if hit:
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True)
def action_set(P, mset: np.ndarray, action: int) -> np.ndarray:
    """[A]: the members of [M] that advocate ``action``."""
    act = P.act
    out = np.empty(mset.shape[0], dtype=np.int64)
    k = 0
    for i in mset:
        if act[i] == action:
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True)
def append(P, cond_row, action, p, e, f, a_s, experience, timestamp, numerosity, mu) -> int:
    """Add a macro-classifier at the end of the live rows, with the next free uid; returns its
    row."""
    meta, cond, care, value, book = P.meta, P.cond, P.care, P.value, P.book
    i = meta[META_MACRO]
    P.act[i] = action
    P.pred[i] = p
    P.err[i] = e
    P.fit[i] = f
    P.aset[i] = a_s
    P.exp[i] = experience
    P.ts[i] = timestamp
    P.num[i] = numerosity
    P.mu[i] = mu
    P.uid[i] = meta[META_NEXT_UID]
    meta[META_NEXT_UID] += 1
    meta[META_MACRO] += 1
    meta[META_MICRO] += numerosity
    meta[META_VERSION] += 1
    # P is not read past here (see ``Columns``): the calls below count only these references
    for j in range(cond.shape[1]):
        cond[i, j] = cond_row[j]
    for w in range(care.shape[1]):
        care[i, w], value[i, w] = condition_words(cond_row, w)
    log_change(book, meta[META_VERSION], -1, -1, -1)  # an append moves no row
    return i


@njit(cache=True, error_model="numpy")
def log_change(book: np.ndarray, version: int, row: int, moved: int, uid: int) -> None:
    """Log the change that made ``version``: ``row`` emptied by a removal (-1: an append),
    ``moved`` the row moved into it (-1: none), ``uid`` the classifier removed. (numpy's error
    model: the ring's ``%`` raises nothing, which spares its callers reference counts.)"""
    e = version % book.shape[1]
    book[LOG_ROW, e] = row
    book[LOG_MOVED, e] = moved
    book[LOG_UID, e] = uid


@njit(cache=True)
def remove(P, i: int) -> int:
    """Remove row i whole (all its micro-classifiers); the last row moves into its place.

    Returns the row that moved (now at i), or -1 when i was the last row.
    """
    meta, cond, care, value, book = P.meta, P.cond, P.care, P.value, P.book
    last = meta[META_MACRO] - 1
    gone = P.uid[i]
    meta[META_MICRO] -= P.num[i]
    meta[META_MACRO] = last
    meta[META_VERSION] += 1
    # row last into row i (a copy onto itself when i is the last row)
    for j in range(cond.shape[1]):
        cond[i, j] = cond[last, j]
    for w in range(care.shape[1]):
        care[i, w] = care[last, w]
        value[i, w] = value[last, w]
    P.act[i] = P.act[last]
    P.pred[i] = P.pred[last]
    P.err[i] = P.err[last]
    P.fit[i] = P.fit[last]
    P.aset[i] = P.aset[last]
    P.exp[i] = P.exp[last]
    P.ts[i] = P.ts[last]
    P.num[i] = P.num[last]
    P.uid[i] = P.uid[last]
    P.mu[i] = P.mu[last]
    moved = last if i != last else -1
    log_change(book, meta[META_VERSION], i, moved, gone)
    return moved


@njit(cache=True)
def find_identical(P, cond_row: np.ndarray, action: int) -> int:
    """The first row (in row order) with exactly this condition and action, or -1."""
    act, care, value = P.act, P.care, P.value
    n = P.meta[META_MACRO]
    words = care.shape[1]
    if words == 0:  # no inputs: every condition is the same
        for i in range(n):
            if act[i] == action:
                return i
        return -1
    c0, v0 = condition_words(cond_row, 0)
    for i in range(n):  # the three tests in one (``&``, not ``and``): rarely true
        if (act[i] == action) & (care[i, 0] == c0) & (value[i, 0] == v0):
            same = True
            for w in range(1, words):  # conditions over more than 64 inputs
                c, v = condition_words(cond_row, w)
                if care[i, w] != c or value[i, w] != v:
                    same = False
                    break
            if same:
                return i
    return -1


@njit(cache=True)
def insert_in_population(P, cond_row, action, p, e, f, a_s, timestamp, mu) -> int:
    """Butz & Wilson's INSERT IN POPULATION: merge into an identical macro-classifier
    (numerosity + 1; it keeps its own μ) or append a new one. Returns the row."""
    i = find_identical(P, cond_row, action)
    if i >= 0:
        P.num[i] += 1
        P.meta[META_MICRO] += 1
        return i
    return append(P, cond_row, action, p, e, f, a_s, 0, timestamp, 1, mu)


@njit(cache=True)
def insert_summing(P, cond_row, action, p, e, f, a_s, timestamp, mu, prefix, known):
    """``insert_in_population`` whose search for an identical row also runs the running sums of
    F in row order, ``prefix``, on from row ``known`` (rows ``0 .. known-1`` hold them already)
    to the last live row: the sums DELETE FROM POPULATION forms next (``ga.deletion``), made in
    the same pass as the search (the serial sum's latency, not the comparisons, sets the pace).
    Returns the row and how many rows' sums are known now."""
    act, care, value, fit, meta = P.act, P.care, P.value, P.fit, P.meta
    n = meta[META_MACRO]
    if care.shape[1] != 1:  # no inputs, or over 64: the search as it is
        return insert_in_population(P, cond_row, action, p, e, f, a_s, timestamp, mu), known
    c0, v0 = condition_words(cond_row, 0)
    found = -1
    for i in range(known):  # these rows' sums are known: the search alone
        if care[i, 0] == c0 and (act[i] == action) & (value[i, 0] == v0):
            found = i
            break
    total = prefix[known - 1] if known > 0 else 0.0
    for i in range(known, n):
        total += fit[i]
        prefix[i] = total
        if care[i, 0] == c0 and found < 0 and (act[i] == action) & (value[i, 0] == v0):
            found = i
    known = max(known, n)
    if found >= 0:
        P.num[found] += 1
        meta[META_MICRO] += 1
        return found, known
    return append(P, cond_row, action, p, e, f, a_s, 0, timestamp, 1, mu), known


@njit(cache=True)
def rows_of(P, uids: np.ndarray) -> np.ndarray:
    """The live rows whose uid is in ``uids``, in row order (a removed classifier is gone)."""
    return uid_rows(P.uid, P.meta[META_MACRO], uids)


@njit(cache=True)
def uid_rows(uid: np.ndarray, n: int, uids: np.ndarray) -> np.ndarray:
    """Those of rows ``0 .. n-1`` whose ``uid`` is in ``uids``, in row order."""
    wanted = np.sort(uids)
    m = wanted.shape[0]
    out = np.empty(min(n, m), dtype=np.int64)
    if m == 0:
        return out
    # a 4096-bit filter of the wanted uids: most rows are passed over after one test
    seen = np.zeros(64, dtype=np.uint64)
    for u in wanted:
        seen[(u >> 6) & 63] |= np.uint64(1) << np.uint64(u & 63)
    k = 0
    for i in range(n):
        u = uid[i]
        if (seen[(u >> 6) & 63] >> np.uint64(u & 63)) & np.uint64(1):
            j = np.searchsorted(wanted, u)
            if j < m and wanted[j] == u:
                out[k] = i
                k += 1
    return out[:k]


@njit(cache=True)
def follow(book: np.ndarray, now: int, rows: np.ndarray, uids: np.ndarray, version: int) -> bool:
    """Bring ``rows``, rows of classifiers at population ``version``, up to version ``now`` in
    place, from ``book``'s log: a row that moved follows its classifier, a removed one becomes -1
    and its uid goes to ``uids`` (when not empty). Returns False, ``rows`` unchanged, when the
    log no longer reaches back to ``version``."""
    size = book.shape[1]
    if now - version > size or version > now:
        return False
    for v in range(version + 1, now + 1):
        e = v % size
        gone = book[LOG_ROW, e]
        if gone < 0:
            continue  # an append: no row moved
        moved = book[LOG_MOVED, e]
        for j in range(rows.shape[0]):
            r = rows[j]
            if r == gone:
                rows[j] = -1
                if uids.shape[0] > 0:
                    uids[j] = book[LOG_UID, e]
            elif r == moved and moved >= 0:  # (a removed member, -1, stays removed)
                rows[j] = gone
    return True


@njit(cache=True)
def remember_set(P, rows: np.ndarray, version: int) -> None:
    """Remember the rows of the action set formed at population ``version`` (brought up to now
    when rows moved since) and its members' uids, so that its update can skip ``rows_of``
    (``member_rows``)."""
    book, meta, uid = P.book, P.meta, P.uid
    k = rows.shape[0]
    kept, members = book[SET_ROWS, :k], book[SET_UIDS, :k]
    kept[:] = rows
    if not follow(book, meta[META_VERSION], kept, members, version):
        meta[META_SET_SIZE] = 0
        meta[META_SET_VERSION] = -1  # nothing remembered
        return
    for j in range(k):
        if kept[j] >= 0:
            members[j] = uid[kept[j]]
    meta[META_SET_SIZE] = k
    meta[META_SET_VERSION] = meta[META_VERSION]


@njit(cache=True)
def member_rows(P, uids: np.ndarray) -> np.ndarray:
    """``rows_of(P, uids)``, taken from the remembered set (brought up to now) when ``uids`` are
    its members: the common case, [A] between ``act`` and its update."""
    book, meta, uid = P.book, P.meta, P.uid
    k = meta[META_SET_SIZE]
    version = meta[META_SET_VERSION]
    if version < 0 or k != uids.shape[0]:
        return uid_rows(uid, meta[META_MACRO], uids)
    kept, members = book[SET_ROWS, :k], book[SET_UIDS, :k]
    for j in range(k):
        if members[j] != uids[j]:
            return uid_rows(uid, meta[META_MACRO], uids)
    if not follow(book, meta[META_VERSION], kept, members, version):
        meta[META_SET_VERSION] = -1
        return uid_rows(uid, meta[META_MACRO], uids)
    meta[META_SET_VERSION] = meta[META_VERSION]
    out = np.empty(k, dtype=np.int64)
    n = 0
    for j in range(k):  # the live members, into row order (insertion: they are nearly sorted)
        r = kept[j]
        if r < 0:
            continue
        q = n
        while q > 0 and out[q - 1] > r:
            out[q] = out[q - 1]
            q -= 1
        out[q] = r
        n += 1
    return out[:n]
