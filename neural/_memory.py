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

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._pending.clear()
        generator = torch.Generator()
        if "rng" in state:
            generator.set_state(state["rng"])
        self._new_buffer(generator)
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])
