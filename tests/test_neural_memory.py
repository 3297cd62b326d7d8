"""The replay memory (neural._memory) against the TorchRL ReplayBuffer it replaced: the same
rows, the same samples (same draws from the same generator), the same FIFO overwriting, the same
saved state, and files of either one load into the other and continue identically."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from neural_reference import TorchRLMemory  # noqa: E402

from neural._memory import MAX_PENDING, Memory  # noqa: E402

pytestmark = pytest.mark.neural

DTYPES = {"state": np.float32, "action": np.int64, "target": np.float32}


def pair(capacity: int, seed: int) -> tuple[Memory, TorchRLMemory]:
    return (Memory(capacity, torch.Generator().manual_seed(seed), DTYPES),
            TorchRLMemory(capacity, torch.Generator().manual_seed(seed), DTYPES))  # fmt: skip


def same_rows(a, b, what: str) -> None:
    assert (a is None) == (b is None), what
    if a is None:
        return
    assert set(a.keys()) == set(DTYPES), what
    for key in DTYPES:
        x, y = a[key], b[key]
        assert x.dtype == y.dtype and x.shape == y.shape, (what, key, x.shape, y.shape)
        assert torch.equal(x, y), (what, key)


def ref_rows(ref: TorchRLMemory):
    n = ref.stored()
    return {k: ref.buffer.storage[:n][k] for k in DTYPES} if n else None


def same_state(a: dict, b: dict, what: str) -> None:
    """Two saved states, equal but for the rows a storage never wrote (uninitialised there)."""
    assert set(a) == set(b), what
    if "rng" in a:
        assert torch.equal(a["rng"], b["rng"]), what
        return
    x, y = a["buffer"], b["buffer"]
    n = x["_storage"]["_len"]
    rows_x, rows_y = x["_storage"]["_storage"], y["_storage"]["_storage"]
    assert set(rows_x) == set(rows_y) == set(DTYPES), what
    for key in DTYPES:
        assert rows_x[key].dtype == rows_y[key].dtype and rows_x[key].shape == rows_y[key].shape
        assert torch.equal(rows_x[key][:n], rows_y[key][:n]), (what, key)
    strip = lambda s: {k: v for k, v in s.items() if k not in ("_storage", "_rng")}  # noqa: E731
    assert strip(x) == strip(y), what
    assert {k: v for k, v in x["_storage"].items() if k != "_storage"} == {
        k: v for k, v in y["_storage"].items() if k != "_storage"
    }, what
    assert torch.equal(x["_rng"][0], y["_rng"][0]) and x["_rng"][1] == y["_rng"][1], what


def add(memory, rows: list[tuple], at_once: bool = False) -> None:
    """One ``add`` per row, or (``at_once``) one ``add_rows`` of them all."""
    if at_once:
        memory.add_rows(*(np.array(col) for col in zip(*rows)))
    else:
        for row in rows:
            memory.add(*row)


def drive(mine, ref, rng: np.random.Generator, steps: int, n_bits: int = 4) -> None:
    """The same random mix of calls on both, every answer compared."""
    for i in range(steps):
        what = f"call {i}"
        op = rng.random()
        if op < 0.8:
            rows = [
                (rng.integers(0, 2, n_bits).astype(np.float32), int(rng.integers(6)),
                 float(rng.normal()) / 1000)
                for _ in range(int(rng.integers(1, 7)))
            ]  # fmt: skip
            add(mine, rows, at_once=op < 0.4)
            add(ref, rows)
        elif op < 0.9:
            k = int(rng.integers(0, 9))
            same_rows(mine.fresh_and_replay(k), ref.fresh_and_replay(k), what)
        elif op < 0.95:
            mine.flush()
            ref.flush()
            same_rows(mine.rows(), ref_rows(ref), what)
            if ref.stored():
                k = int(rng.integers(1, 9))
                same_rows(mine.sample(k), ref.sample(k), what)
        else:
            same_state(mine.state_dict(), ref.state_dict(), what)
        assert len(mine) == len(ref) and mine.stored() == ref.stored(), what
    same_state(mine.state_dict(), ref.state_dict(), "end")
    assert torch.equal(mine._generator.get_state(), ref.buffer._rng.get_state()
                       if ref.stored() else ref._generator.get_state())  # fmt: skip


@pytest.mark.parametrize("capacity", [1, 3, 7, 50, 5000])
def test_the_ring_samples_and_overwrites_as_torchrl_did(capacity):
    mine, ref = pair(capacity, seed=capacity)
    drive(mine, ref, np.random.default_rng(capacity), 1500)


@pytest.mark.parametrize("capacity", [5, 600])
def test_more_pending_rows_than_the_memory_holds_or_than_max_pending(capacity):
    """A block of pending rows longer than the memory (its last rows stay, as TorchRL's
    duplicate-index write left them) or than MAX_PENDING (flushed on the way, its first rows
    then no longer fresh), added row by row or at once."""
    mine, ref = pair(capacity, seed=1)
    rng = np.random.default_rng(1)
    for n in (MAX_PENDING + 37, 3, 2 * MAX_PENDING, 1, 700):
        rows = [
            (rng.integers(0, 2, 4).astype(np.float32), int(rng.integers(6)), float(rng.normal()))
            for _ in range(n)
        ]
        add(mine, rows, at_once=n % 2 == 1)
        add(ref, rows)
        same_rows(mine.fresh_and_replay(32), ref.fresh_and_replay(32), f"after {n}")
        same_state(mine.state_dict(), ref.state_dict(), f"after {n}")


def test_empty_memory_saves_its_generator_and_refuses_to_sample():
    mine, ref = pair(10, seed=3)
    same_state(mine.state_dict(), ref.state_dict(), "empty")
    mine.flush()
    assert mine.fresh_and_replay(4) is None and mine.rows() is None
    with pytest.raises(RuntimeError, match="empty storage"):
        mine.sample(1)


@pytest.mark.parametrize("capacity", [3, 50])
@pytest.mark.parametrize("direction", ["torchrl->ring", "ring->torchrl"])
def test_a_saved_state_loads_into_the_other_and_both_continue_alike(capacity, direction):
    """Files saved before the ring (TorchRL's state) load into it, and the other way round."""
    mine, ref = pair(capacity, seed=4)
    rng = np.random.default_rng(4)
    drive(mine, ref, rng, 300)
    saved = (ref if direction == "torchrl->ring" else mine).state_dict()
    check = Memory(capacity, torch.Generator(), DTYPES)
    check.check_state(saved, {"state": (4,), "action": (), "target": ()}, "memory")
    mine2 = Memory(capacity, torch.Generator().manual_seed(99), DTYPES)
    ref2 = TorchRLMemory(capacity, torch.Generator().manual_seed(98), DTYPES)
    mine2.load_state_dict(saved)
    ref2.load_state_dict(saved)
    same_rows(mine2.rows(), ref_rows(ref2), "rows")
    drive(mine2, ref2, np.random.default_rng(5), 300)


def test_an_empty_saved_state_loads_its_generator():
    mine, ref = pair(10, seed=6)
    saved = ref.state_dict()
    mine2 = Memory(10, torch.Generator().manual_seed(1), DTYPES)
    mine2.load_state_dict(saved)
    drive(mine2, ref, np.random.default_rng(6), 200)
