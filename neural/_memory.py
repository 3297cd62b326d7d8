"""Replay memory for the neural models: a TorchRL ``ReplayBuffer`` fed in batches.

Rows are kept in a short pending list and written to the buffer in one ``extend`` when the model
trains (one TensorDict per gradient step instead of one per environment step: the buffer's
per-call cost is what dominates on networks this small). Sampling uses the model's own
``torch.Generator``, so runs are reproducible and two models never share random state.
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


class Memory:
    """A bounded FIFO replay memory of rows with named fields."""

    def __init__(self, capacity: int, generator: torch.Generator, dtypes: dict[str, Any]):
        self.capacity = int(capacity)
        self.dtypes = dict(dtypes)
        self._new_buffer(generator)
        self._pending: list[tuple] = []

    def _new_buffer(self, generator: torch.Generator) -> None:
        # while the buffer is empty, self._generator is the one it samples with (a buffer that
        # loads a state replaces its generator by one restored from that state)
        self._generator = generator
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(self.capacity), generator=generator)

    def add(self, *row: Any) -> None:
        """One row, its fields in the order of ``dtypes``."""
        self._pending.append(row)
        if len(self._pending) >= MAX_PENDING:
            self.flush()

    def flush(self) -> TensorDict | None:
        """Write the pending rows to the buffer; returns them (None when there were none)."""
        if not self._pending:
            return None
        columns = zip(*self._pending)
        td = TensorDict(
            {
                name: torch.from_numpy(np.asarray(np.stack(col) if np.ndim(col[0]) else col,
                                                  dtype=dtype))
                for (name, dtype), col in zip(self.dtypes.items(), columns)
            },
            batch_size=[len(self._pending)],
        )  # fmt: skip
        self._pending.clear()
        self.buffer.extend(td)
        return td

    def sample(self, n: int) -> TensorDict:
        return self.buffer.sample(n)

    def fresh_and_replay(self, k: int) -> TensorDict | None:
        """The rows added since the last call, then ``min(k, stored)`` rows sampled from the
        buffer (the batch of one training step); None when the buffer is empty."""
        fresh = self.flush()
        n = self.stored()
        if n == 0:
            return None
        parts = [fresh] if fresh is not None else []
        if min(k, n):
            parts.append(self.sample(min(k, n)))
        return torch.cat(parts) if parts else None

    def stored(self) -> int:
        """Rows in the buffer (not counting pending ones)."""
        return len(self.buffer)

    def __len__(self) -> int:
        return min(len(self.buffer) + len(self._pending), self.capacity)

    def state_dict(self) -> dict[str, Any]:
        """Contents and sampling state (the pending rows are flushed first)."""
        self.flush()
        if len(self.buffer):
            return {"buffer": self.buffer.state_dict()}
        return {"rng": self._generator.get_state()}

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

    def rows(self) -> TensorDict | None:
        """The stored rows (None when there are none; pending rows are not counted)."""
        n = self.stored()
        return self.buffer.storage[:n] if n else None

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._pending.clear()
        generator = torch.Generator()
        if "rng" in state:
            generator.set_state(state["rng"])
        self._new_buffer(generator)
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])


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
