"""One run of a sweep, as a worker (a local process or a Ray task) does it.

The run is the ordinary runner (``experiments.run.execute.execute``) into a temporary folder on the
worker's machine; the worker returns the folder's files as bytes and the driver writes them into
the sweep's folder. So a run's files are those of ``sgxcs run CONFIG --seed S``, the worker needs
no access to the sweep's disk (a Ray cluster's nodes share none), and only the driver writes.

The temporary folder (``sgxcs-sweep-*``) is removed however the run ends; a worker killed
outright (SIGKILL, out of memory) cannot remove its own, so each run's process holds a lock on
its folder while it lives, and the next run on the machine (or the driver, once its workers
stopped) removes every such folder whose lock is free: its process is gone (:func:`reap`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from experiments.study.workers import limit_torch_threads

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: folders of killed workers stay
    fcntl = None  # type: ignore[assignment]

#: The file whose presence marks a run complete; the driver writes it last.
SUMMARY = "summary.json"
#: The prefix of a run's temporary folder (in the system's temp folder).
SCRATCH_PREFIX = "sgxcs-sweep-"
#: Written into a temporary folder once its process holds the folder's lock.
_OWNED = ".owner"
#: A run folder being made (locked and marked, not yet renamed to SCRATCH_PREFIX*).
_STAGING_PREFIX = ".sgxcs-sweep-new-"
#: A staging folder this old whose lock is free was left by a process killed while making it.
STAGING_STALE_S = 600.0


def compute(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """Run ``config`` with ``seed``; ``{"files": {name: bytes}, "wall_s": seconds}``."""
    from experiments.run.execute import execute  # imports envs, which registers the environments

    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    first = [True]

    def on_trial(_trial) -> None:
        if first[0]:  # the models are built now: a neural one may have imported torch
            first[0] = False
            limit_torch_threads()

    with scratch() as tmp:
        summary = execute(config, seed, tmp, progress=False, on_trial=on_trial)
        files = {
            p.name: p.read_bytes()
            for p in sorted(tmp.iterdir())
            if p.is_file() and p.name != _OWNED
        }
    if SUMMARY not in files or "trials.csv" not in files:
        raise RuntimeError(f"the run wrote no {SUMMARY} / trials.csv (files: {sorted(files)})")
    return {"files": files, "wall_s": float(summary["wall_s"])}


def warm_up() -> None:
    """What a worker loads once, before its first run (the local backend's ``prepare``): the
    runner, which imports the environments and the models, and the compiled XCS routines (from
    numba's cache). A run would load them itself; loaded early, they load while the driver
    prepares the study rather than in the first run."""
    import experiments.run.execute  # noqa: F401  (imports envs, which registers the environments)
    from sgxcs.warm import warm_up as load_compiled

    load_compiled()


def compute_safe(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """:func:`compute`, with an exception returned as ``{"ok": False, "error", "traceback"}``
    (a run that fails is recorded, not retried: the same config and seed would fail again)."""
    try:
        return {"ok": True, **compute(config, seed)}
    except Exception as e:  # noqa: BLE001 - any failure of the run is its result
        return {
            "ok": False,
            "error": f"{type(e).__name__}: {e}",
            "traceback": traceback.format_exc(),
        }


@contextlib.contextmanager
def scratch() -> Iterator[Path]:
    """A new temporary folder for one run, removed when the block ends however it ends; this
    process holds its lock meanwhile, so that :func:`reap` knows it is in use. The folders of
    processes that died are removed first."""
    reap()
    # made under a name that ``reap`` does not look at, locked and marked, then renamed (the lock
    # is the folder's, so it moves with it): a folder named SCRATCH_PREFIX* always has its mark,
    # however early its process is killed
    staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX))
    fd = os.open(staging, os.O_RDONLY)
    path = staging
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        (staging / _OWNED).write_text(f"{os.getpid()}\n")
        path = staging.with_name(SCRATCH_PREFIX + staging.name[len(_STAGING_PREFIX) :])
        os.rename(staging, path)
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
        os.close(fd)


def reap(folder: str | Path | None = None) -> list[Path]:
    """Remove the run folders (``sgxcs-sweep-*`` in ``folder``, default the system's temp
    folder) left by processes that died: those whose lock no process holds. Returns them."""
    removed = []
    root = Path(folder or tempfile.gettempdir())
    for path in scratch_left(root):
        if _abandoned(path):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    for path in sorted(root.glob(f"{_STAGING_PREFIX}*")):  # killed before its rename
        with contextlib.suppress(OSError):
            if time.time() - path.stat().st_mtime > STAGING_STALE_S and _unlocked(path):
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
    return removed


def scratch_left(folder: str | Path | None = None) -> list[Path]:
    """The run folders (``sgxcs-sweep-*``) still in ``folder`` (default the system's temp
    folder), in use or not."""
    return sorted(Path(folder or tempfile.gettempdir()).glob(f"{SCRATCH_PREFIX}*"))


def _unlocked(path: Path) -> bool:
    """Is the lock of folder ``path`` free (no process holds it)?"""
    if fcntl is None:
        return False
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def _abandoned(path: Path) -> bool:
    """Did the process that made ``path`` die? Its lock is free and its mark is there (every
    SCRATCH_PREFIX* folder has its mark: ``scratch`` renames it only once it is marked)."""
    return _unlocked(path) and (path / _OWNED).is_file()
