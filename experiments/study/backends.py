"""Where a sweep's runs are computed: local worker processes (default) or a Ray cluster.

Both take the same tasks and call ``done(task, outcome)`` in the driver for each, where the
outcome is what :func:`experiments.study.compute.compute_safe` returns (``ok``, ``files``,
``wall_s`` or ``error``), plus ``attempts``. A run that raises is a failed run (recorded, not
retried); a worker that dies (killed, out of memory, a crash in compiled code) has its run
started again, up to ``retries`` more times, and then the run is recorded as failed.

The local backend keeps ``jobs`` worker processes (spawned: ``import torchrl`` sets the start
method to spawn anyway, so workers import and register everything themselves), each doing one
run at a time, so a dead worker's run is known exactly. Workers die with the driver (Linux).
The Ray backend (``--backend ray``) imports Ray only when it is used; a cluster address where
nothing answers within ``CONNECT_TIMEOUT_S`` is refused at once, and a local Ray instance it
starts is watched by a small process of its own that stops the instance's processes when the
driver dies, even by SIGKILL (Linux). Either backend removes the temporary folders of runs it
stopped or that died (``compute.reap``) before it returns.
"""

from __future__ import annotations

import contextlib
import os
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing import connection, get_context
from typing import Any

from experiments.study.compute import compute_safe, reap
from experiments.study.workers import cpu_count, init_worker

Done = Callable[["Task", dict[str, Any]], None]


@dataclass(frozen=True)
class Task:
    """One run to compute: the cell's key, its config and the seed."""

    key: str
    config: dict[str, Any]
    seed: int


#: What a Ctrl-C of a sweep says (its workers stopped, their temporary folders removed).
INTERRUPTED = (
    "interrupted; the runs finished so far are kept, and the same command computes the others"
)


@contextlib.contextmanager
def _interrupt_says_so():
    """A bare Ctrl-C (KeyboardInterrupt without a message) says what became of the runs."""
    try:
        yield
    except KeyboardInterrupt as e:
        if str(e):
            raise
        raise KeyboardInterrupt(INTERRUPTED) from None


# -- local processes --------------------------------------------------------------------------


def _serve(conn, parent: int, work: Callable[..., dict[str, Any]]) -> None:
    """A worker: set up as reproduce's workers are (one thread for numerical libraries, die
    with the driver, Ctrl-C is the driver's), then do runs."""
    init_worker(parent)
    while True:
        try:
            item = conn.recv()
        except EOFError:
            return
        if item is None:
            return
        try:
            outcome = work(*item)
        except Exception as e:  # noqa: BLE001 - a run that raises is a failed run
            outcome = {
                "ok": False,
                "error": f"{type(e).__name__}: {e}",
                "traceback": traceback.format_exc(),
            }
        conn.send(outcome)


class _Worker:
    def __init__(self, ctx, work: Callable[..., dict[str, Any]]) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, os.getpid(), work), daemon=True)
        self.proc.start()
        child.close()
        self.task: tuple[Task, int] | None = None  # (task, attempt)


class LocalBackend:
    """``jobs`` worker processes on this machine."""

    name = "local"

    def __init__(
        self, jobs: int = 0, retries: int = 2, work: Callable[..., dict[str, Any]] = compute_safe
    ) -> None:
        if retries < 0:
            raise ValueError(f"--retries {retries}: expected a number >= 0")
        self.jobs = jobs if jobs and jobs > 0 else cpu_count()
        self.retries = retries
        self.work = work

    def describe(self) -> dict[str, Any]:
        return {"backend": self.name, "jobs": self.jobs, "retries": self.retries}

    def _died(self, w: _Worker, queue: deque, done: Done) -> None:
        """Worker ``w`` died during its run: start the run again, or record it as failed."""
        w.proc.join()
        task, attempt = w.task
        if attempt <= self.retries:
            queue.appendleft((task, attempt + 1))
            return
        error = (
            f"the worker process died (exit code {w.proc.exitcode}) in each of {attempt} attempts"
        )
        done(task, {"ok": False, "attempts": attempt, "error": error})

    def run(self, tasks: Sequence[Task], done: Done) -> None:
        with _interrupt_says_so():
            self._run(tasks, done)

    def _run(self, tasks: Sequence[Task], done: Done) -> None:
        queue: deque[tuple[Task, int]] = deque((t, 1) for t in tasks)
        if not queue:
            return
        ctx = get_context("spawn")
        workers: list[_Worker] = []
        try:
            while queue or any(w.task for w in workers):
                while queue and len(workers) < self.jobs:
                    workers.append(_Worker(ctx, self.work))
                for w in workers:
                    if w.task is None and queue:
                        w.task = queue.popleft()
                        with contextlib.suppress(OSError):  # a dead worker: seen below
                            w.conn.send((w.task[0].config, w.task[0].seed))
                busy = [w for w in workers if w.task is not None]
                ready = set(
                    connection.wait([w.conn for w in busy] + [w.proc.sentinel for w in busy])
                )
                for w in busy:
                    if w.conn in ready:
                        try:
                            outcome = w.conn.recv()
                        except (EOFError, OSError):
                            outcome = None  # it died while sending: handled below
                        if outcome is not None:
                            task, attempt = w.task
                            w.task = None
                            done(task, {**outcome, "attempts": attempt})
                    if w.task is not None and (w.proc.sentinel in ready or not w.proc.is_alive()):
                        workers.remove(w)
                        self._died(w, queue, done)
        finally:
            for w in workers:
                with contextlib.suppress(OSError, BrokenPipeError):
                    if w.task is None:
                        w.conn.send(None)
            for w in workers:
                w.proc.join(timeout=5 if w.task is None else 0)
                if w.proc.is_alive():
                    w.proc.kill()
                    w.proc.join()
            reap()  # the temporary folders of runs whose worker was killed or died


class InProcessBackend:
    """Every run in this process, one after the other: no worker to spawn, so what this process
    registered (a reading of line 11, a model) is what the runs use; for a notebook, a test or
    a debugger. A run that raises is a failed run, as in a worker."""

    name = "in-process"
    jobs = 1

    def __init__(self, work: Callable[..., dict[str, Any]] = compute_safe) -> None:
        self.work = work

    def describe(self) -> dict[str, Any]:
        return {"backend": self.name, "jobs": 1, "retries": 0}

    def run(self, tasks: Sequence[Task], done: Done) -> None:
        with _interrupt_says_so():
            for task in tasks:
                done(task, {**self.work(task.config, task.seed), "attempts": 1})
