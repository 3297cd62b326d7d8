"""Where a sweep's runs are computed: local worker processes (default) or a Ray cluster.

Both take the same tasks and call ``done(task, outcome)`` in the driver for each, where the
outcome is what :func:`experiments.study.compute.compute_safe` returns (``ok``, ``files``,
``wall_s`` or ``error``), plus ``attempts``. A run that raises is a failed run (recorded, not
retried); a worker that dies (killed, out of memory, a crash in compiled code) has its run
started again, up to ``retries`` more times, and then the run is recorded as failed.

The local backend keeps ``jobs`` worker processes (spawned: ``import torchrl`` sets the start
method to spawn anyway, so workers import and register everything themselves), each doing one
run at a time, so a dead worker's run is known exactly. Workers die with the driver (Linux).
``start()`` starts them early (the engine does, before it checks and prepares the study): each
loads what a run needs (``compute.warm_up``: the runner, the environments, the compiled XCS
routines) before its first run, while the driver works; ``close()`` stops workers that ``run``
never used (a refused study, nothing left to compute). A worker gets its next run before the
driver stores its last one (``done``: files written and synced), and a worker left with nothing
to do is stopped at once.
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

from experiments.study.compute import compute_safe, reap, warm_up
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


def _serve(
    conn, parent: int, work: Callable[..., dict[str, Any]], prepare: Callable[[], None] | None
) -> None:
    """A worker: set up as reproduce's workers are (one thread for numerical libraries, die
    with the driver, Ctrl-C is the driver's), load what a run needs (``prepare``), then do
    runs."""
    init_worker(parent)
    if prepare is not None:
        prepare()  # a run sent meanwhile waits in the pipe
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
    def __init__(self, ctx, work: Callable[..., dict[str, Any]], prepare) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_serve, args=(child, os.getpid(), work, prepare), daemon=True
        )
        self.proc.start()
        child.close()
        self.task: tuple[Task, int] | None = None  # (task, attempt)

    def kill(self) -> None:
        """Stop at once: a worker without a run holds nothing (its run's temporary folder is
        removed before its result is sent), and its own exit would spend a second or so tearing
        down numba and the rest; or one whose run is abandoned (an error, Ctrl-C)."""
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()


class LocalBackend:
    """``jobs`` worker processes on this machine. ``prepare``: what each worker does once before
    its first run (default: ``compute.warm_up`` where ``work`` is the ordinary run).

    A worker left without a run (none is queued) is stopped at once, so that the last runs and
    what follows them (a study's page) have the CPU to themselves."""

    name = "local"

    def __init__(
        self,
        jobs: int = 0,
        retries: int = 2,
        work: Callable[..., dict[str, Any]] = compute_safe,
        prepare: Callable[[], None] | None = None,
    ) -> None:
        if retries < 0:
            raise ValueError(f"--retries {retries}: expected a number >= 0")
        self.jobs = jobs if jobs and jobs > 0 else cpu_count()
        self.retries = retries
        self.work = work
        self.prepare = prepare if prepare is not None or work is not compute_safe else warm_up
        self._started: list[_Worker] = []

    def start(self) -> None:
        """Start the ``jobs`` workers now, so that they load what a run needs while the caller
        prepares the runs; ``run`` takes them, ``close`` stops them if ``run`` never does."""
        if not self._started:
            ctx = get_context("spawn")
            self._started = [_Worker(ctx, self.work, self.prepare) for _ in range(self.jobs)]

    def close(self) -> None:
        """Stop the workers ``start`` started and ``run`` did not take (none has a run)."""
        unused, self._started = self._started, []
        for w in unused:
            w.kill()

    def describe(self) -> dict[str, Any]:
        return {"backend": self.name, "jobs": self.jobs, "retries": self.retries}

    def _died(self, w: _Worker, queue: deque, done: Done) -> None:
        """Worker ``w`` died during its run: start the run again, or record it as failed."""
        w.kill()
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

    @staticmethod
    def _stop_idle(workers: list[_Worker]) -> None:
        """Stop every worker without a run (no run is queued for it)."""
        for w in [w for w in workers if w.task is None]:
            workers.remove(w)
            w.kill()

    def _run(self, tasks: Sequence[Task], done: Done) -> None:
        queue: deque[tuple[Task, int]] = deque((t, 1) for t in tasks)
        workers, self._started = self._started, []  # those ``start`` started, if any
        finished: list[tuple[Task, dict[str, Any]]] = []  # came back, not yet given to ``done``
        try:
            for w in workers[len(queue) :]:  # more workers than runs: the others stop now
                w.kill()
            del workers[len(queue) :]
            if not queue:
                return
            ctx = get_context("spawn")
            while queue or finished or any(w.task for w in workers):
                while queue and len(workers) < self.jobs:
                    workers.append(_Worker(ctx, self.work, self.prepare))
                for w in workers:
                    if w.task is None and queue:
                        w.task = queue.popleft()
                        with contextlib.suppress(OSError):  # a dead worker: seen below
                            w.conn.send((w.task[0].config, w.task[0].seed))
                if not queue:
                    self._stop_idle(workers)  # nothing left for them
                # the results that came in: stored now, while their workers do their next runs
                while finished:
                    done(*finished.pop(0))
                busy = [w for w in workers if w.task is not None]
                if not busy:
                    continue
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
                            finished.append((task, {**outcome, "attempts": attempt}))
                    if w.task is not None and (w.proc.sentinel in ready or not w.proc.is_alive()):
                        workers.remove(w)
                        self._died(w, queue, done)
        except KeyboardInterrupt:
            while finished:  # a run that came back is kept, as if it came just before
                done(*finished.pop(0))
            raise
        finally:
            for w in workers:  # idle now, or a run still going (an error, Ctrl-C)
                w.kill()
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
