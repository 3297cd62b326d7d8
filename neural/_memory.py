"""Replay memory for the neural models: a preallocated ring of numpy arrays (torch tensors share
their memory), first in first out, sampled with the model's own ``torch.Generator``, so runs are
reproducible and two models never share random state.

Why not TorchRL's ``ReplayBuffer`` on the hot path: on networks this small its per-call cost (a
TensorDict per ``extend`` and per sample, its writer, storage and sampler layers) was nearly a
third of a DQN's gradient step. The ring does what ``ReplayBuffer(storage=LazyTensorStorage(
capacity))`` with its default ``RoundRobinWriter`` and ``RandomSampler`` did, draw for draw:
rows wait in a pending block and are written at the cursor when the model trains (or when
``MAX_PENDING`` accumulate, or on ``state_dict``); a sample is ``torch.randint(0, stored, (n,),
generator=g)``, then those rows copied out (``tests/test_neural_memory.py`` runs both side by
side).

TorchRL stays the file format: ``state_dict`` is a TorchRL ``ReplayBuffer``'s, built by TorchRL
at save time, and ``load_state_dict`` reads one through TorchRL, so files saved before load and
continue as they did.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from sgxcs.checks import count, shown

# TorchRL logs every storage it creates at INFO level to stdout, which would mix with the
# command line's JSON output; keep it to warnings unless the user asked otherwise.
os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")

from tensordict import TensorDict  # noqa: E402
from torchrl.data import LazyTensorStorage, ReplayBuffer  # noqa: E402

#: pending rows flushed into the buffer at the latest when this many have accumulated
MAX_PENDING = 512

#: a batch: field name -> tensor of rows
Rows = dict[str, torch.Tensor]


class Memory:
    """A bounded FIFO replay memory of rows with named fields."""

    def __init__(self, capacity: int, generator: torch.Generator, dtypes: dict[str, Any]):
        self.capacity = int(capacity)
        self.dtypes = dict(dtypes)
        self._generator = generator
        self._clear()

    def _clear(self) -> None:
        """Empty, its arrays not yet made (their row shapes come with the first row)."""
        self._pending = 0  # rows in the pending block
        self._stage: list[np.ndarray] = []  # per field: the pending block, MAX_PENDING rows
        self._ring: list[np.ndarray] = []  # per field: the stored rows, ``capacity`` of them
        self._ring_t: list[torch.Tensor] = []  # the same memory as torch tensors
        self._len = 0  # rows stored
        self._cursor = 0  # where the next row is written
        self._writes = 0  # rows written so far
        self._sample_calls = 0  # sample() calls and rows drawn (TorchRL's counters, saved)
        self._sampled_items = 0

    def _allocate(self, shapes: list[tuple[int, ...]]) -> None:
        self._stage = [np.zeros((MAX_PENDING, *sh), dtype=dt)
                       for sh, dt in zip(shapes, self.dtypes.values())]  # fmt: skip
        self._ring = [np.zeros((self.capacity, *sh), dtype=dt)
                      for sh, dt in zip(shapes, self.dtypes.values())]  # fmt: skip
        self._ring_t = [torch.from_numpy(r) for r in self._ring]

    def add(self, *row: Any) -> None:
        """One row, its fields in the order of ``dtypes`` (converted to them as numpy does)."""
        if not self._stage:
            self._allocate([np.shape(v) for v in row])
        k = self._pending
        for block, v in zip(self._stage, row):
            block[k] = v
        self._pending = k + 1
        if self._pending >= MAX_PENDING:
            self._write_pending()

    def add_rows(self, *columns: np.ndarray) -> None:
        """Rows at once, a column per field (one value per row, ``len`` rows each): the same as
        one ``add`` per row, in order (flushed at the same rows)."""
        n = len(columns[0])
        if not self._stage and n:
            self._allocate([np.shape(c)[1:] for c in columns])
        done = 0
        while done < n:
            k = self._pending
            m = min(n - done, MAX_PENDING - k)
            for block, col in zip(self._stage, columns):
                block[k : k + m] = col[done : done + m]
            self._pending = k + m
            done += m
            if self._pending >= MAX_PENDING:
                self._write_pending()

    def _write_pending(self) -> int:
        """Write the pending rows at the cursor (first in, first out); returns how many. Of a
        block longer than the memory only its last ``capacity`` rows stay, as in TorchRL."""
        n = self._pending
        if not n:
            return 0
        self._pending = 0
        cap = self.capacity
        skip = max(n - cap, 0)  # overwritten within this very block
        at, m = (self._cursor + skip) % cap, n - skip
        head = min(m, cap - at)
        for block, ring in zip(self._stage, self._ring):
            ring[at : at + head] = block[skip : skip + head]
            if head < m:
                ring[: m - head] = block[skip + head : n]
        self._cursor = (self._cursor + n) % cap
        self._writes += n
        self._len = min(self._len + n, cap)
        return n

    def flush(self) -> None:
        """Write the pending rows to the buffer (they are then stored, no longer fresh)."""
        self._write_pending()

    def _draw(self, n: int) -> torch.Tensor:
        """The indices of ``n`` stored rows drawn uniformly with replacement: TorchRL's
        ``RandomSampler`` on a one-dimensional storage, one ``torch.randint`` call."""
        index = torch.randint(0, self._len, (n,), generator=self._generator)
        self._sample_calls += 1
        self._sampled_items += n
        return index

    def sample(self, n: int) -> Rows:
        """``n`` stored rows drawn uniformly with replacement (pending rows are not stored)."""
        if not self._len:
            raise RuntimeError("Cannot sample from an empty storage.")
        index = self._draw(n)
        return {name: t.index_select(0, index) for name, t in zip(self.dtypes, self._ring_t)}

    def fresh_and_replay(self, k: int) -> Rows | None:
        """The rows added since the last call, then ``min(k, stored)`` rows sampled from the
        buffer (the batch of one training step); None when the buffer is empty."""
        fresh = self._write_pending()
        n = self._len
        if n == 0:
            return None
        k = min(k, n)
        if not fresh and not k:
            return None
        index = self._draw(k) if k else None
        out: Rows = {}
        for name, block, ring in zip(self.dtypes, self._stage, self._ring_t):
            parts = [torch.from_numpy(block[:fresh])] if fresh else []
            if index is not None:
                parts.append(ring.index_select(0, index))
            out[name] = torch.cat(parts)
        return out

    def stored(self) -> int:
        """Rows in the buffer (not counting pending ones)."""
        return self._len

    def __len__(self) -> int:
        return min(self._len + self._pending, self.capacity)

    def state_dict(self) -> dict[str, Any]:
        """Contents and sampling state (the pending rows are flushed first), as TorchRL's
        ``ReplayBuffer.state_dict`` gives them (a buffer built from the stored rows, with this
        memory's cursor, counters and generator)."""
        self.flush()
        if not self._len:
            return {"rng": self._generator.get_state()}
        n = self._len
        rows = TensorDict(
            {name: torch.from_numpy(ring[:n]) for name, ring in zip(self.dtypes, self._ring)},
            batch_size=[n],
        )
        buffer = ReplayBuffer(storage=LazyTensorStorage(self.capacity), generator=self._generator)
        buffer.extend(rows)  # rows 0..n-1, as stored
        state = buffer.state_dict()
        state["_writer"]["_cursor"] = self._cursor
        state["_writer"]["_write_count"] = self._writes
        state["_sample_calls"] = self._sample_calls
        state["_sampled_items"] = self._sampled_items
        return {"buffer": state}

    def check_state(self, state: Any, shapes: dict[str, tuple[int, ...]], what: str) -> None:
        """Refuse a saved ``state_dict`` this memory could not continue from, naming ``what``
        and the field: another layout than this memory saves (``_template``), a row count or
        cursor out of step, counters out of 0..2**53, a generator state of another size, or a
        field of another dtype or shape (``shapes``: field -> the shape of one row)."""
        template = self._template(shapes)
        if not isinstance(state, dict) or set(state) not in ({"rng"}, {"buffer"}):
            raise ValueError(f"{what} {shown(state)}: expected a table of 'rng' or 'buffer'")
        if "rng" in state:
            _same(state["rng"], template["rng"], f"{what}.rng")
            return
        saved, like = state["buffer"], template["buffer"]
        _same(saved, like, f"{what}.buffer", counters=_COUNTERS)
        n = count(saved["_storage"]["_len"], f"{what} rows", 1)
        writes = saved["_writer"]["_write_count"]
        if n != min(writes, self.capacity) or saved["_writer"]["_cursor"] != writes % self.capacity:
            raise ValueError(
                f"{what}: {n} rows, cursor {saved['_writer']['_cursor']} after {writes} writes; "
                f"expected min(writes, {self.capacity}) rows and the cursor at writes % "
                f"{self.capacity}"
            )

    def _template(self, shapes: dict[str, tuple[int, ...]]) -> dict[str, Any]:
        """What this memory saves: empty (its generator), and holding one row of ``shapes``."""
        probe = Memory(self.capacity, torch.Generator(), self.dtypes)
        empty = probe.state_dict()
        probe.add(*(np.zeros(shapes[name]) for name in self.dtypes))
        return {**empty, **probe.state_dict()}

    def rows(self) -> Rows | None:
        """The stored rows (None when there are none; pending rows are not counted)."""
        n = self._len
        return {name: t[:n] for name, t in zip(self.dtypes, self._ring_t)} if n else None

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """A ``state_dict`` (checked by ``check_state`` first) in place of this memory's
        contents; a saved buffer is read by TorchRL's own ``load_state_dict``."""
        self._clear()
        self._generator = torch.Generator()
        if "rng" in state:
            self._generator.set_state(state["rng"])
            return
        saved = state["buffer"]
        buffer = ReplayBuffer(storage=LazyTensorStorage(self.capacity))
        buffer.load_state_dict(saved)
        n = len(buffer)
        rows = buffer.storage[:n]
        self._allocate([tuple(rows[name].shape[1:]) for name in self.dtypes])
        for name, ring in zip(self.dtypes, self._ring):
            ring[:n] = rows[name].numpy()
        self._len = n
        self._cursor = int(saved["_writer"]["_cursor"])
        self._writes = int(saved["_writer"]["_write_count"])
        self._sample_calls = int(saved["_sample_calls"])
        self._sampled_items = int(saved["_sampled_items"])
        if saved["_rng"] is not None:  # TorchRL's restore: a new generator in the saved state
            rng, device = saved["_rng"]
            self._generator = torch.Generator(device=device)
            self._generator.set_state(rng)


#: Counters of a saved buffer (any value in 0..2**53; every other plain value must equal what
#: this memory saves itself).
_COUNTERS = ("_len", "_cursor", "_write_count", "_sample_calls", "_sampled_items")


def _same(saved: Any, like: Any, what: str, counters: tuple[str, ...] = ()) -> None:
    """Refuse ``saved`` unless it has the layout of ``like``: the same keys, tensors of the same
    dtype and shape (their rows are checked by the model, which knows their ranges), counters
    (keys in ``counters``) in 0..2**53, and every other plain value equal."""
    if isinstance(like, torch.Tensor):
        if not isinstance(saved, torch.Tensor) or saved.dtype != like.dtype or (
            saved.shape != like.shape
        ):  # fmt: skip
            raise ValueError(f"{what}: expected a {like.dtype} tensor of shape {tuple(like.shape)}")
        return
    if isinstance(like, dict):
        if not isinstance(saved, dict) or set(saved) != set(like):
            raise ValueError(f"{what} {shown(saved)}: expected the fields {sorted(like)}")
        for key in like:
            if key in counters:
                count(saved[key], f"{what}.{key}")
            else:
                _same(saved[key], like[key], f"{what}.{key}", counters)
        return
    if isinstance(like, tuple | list):
        if type(saved) is not type(like) or len(saved) != len(like):
            raise ValueError(f"{what} {shown(saved)}: expected {len(like)} items")
        for i, (a, b) in enumerate(zip(saved, like)):
            _same(a, b, f"{what}[{i}]", counters)
        return
    if type(saved) is not type(like) or saved != like:
        raise ValueError(f"{what}={shown(saved)}: expected {shown(like)}")
