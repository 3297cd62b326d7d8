"""A second process that draws figures while this one goes on (a page's figures cost seconds of
matplotlib each, and a page is drawn once every run is done, when every CPU is free).

``Drawer`` starts one spawned process at once (it imports matplotlib and the modules named
while the caller reads its runs; ``prestart`` starts the next ones earlier still, while a
study's last runs compute, and ``take`` takes them, one each), takes figures as
``draw(function, *args)`` (a module-level function and plain data: arrays, strings, paths) and
``wait()`` returns once every one is drawn, raising the first error a drawing raised. It is set
up as the study engine's workers are: it dies with this process, leaves Ctrl-C to it, and is
stopped (killed if it must be) when the block ends however it ends. Where there is one CPU, or
the process cannot be started or dies, the figures are drawn here instead: a figure is the same
bytes wherever it is drawn (the same function on the same data).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from multiprocessing import get_context
from typing import Any

from experiments.study.workers import cpu_count, init_worker

#: What the figure process imports before its first figure (each page adds its own module).
WARM = ("matplotlib.figure", "matplotlib.backends.backend_agg")


def warm_imports(
    modules: Sequence[str], first: Callable[[], object] | None = None
) -> threading.Thread:
    """Import ``modules`` in a background thread (a page's drawing modules: matplotlib, scipy's
    statistics, ~2 s), while this process waits for its last runs and a CPU is free; one that
    fails to import is left to the page, which then says why. ``first``, where given, is called
    before them (e.g. compiled code the page needs before any module: ``columns.load_compiled``);
    one that fails is left to the page too."""

    def load() -> None:
        if first is not None:
            with contextlib.suppress(Exception):
                first()
        for name in modules:
            with contextlib.suppress(Exception):
                importlib.import_module(name)

    thread = threading.Thread(target=load, name="sgxcs-warm-imports", daemon=True)
    thread.start()
    return thread


def _serve(conn, parent: int, modules: Sequence[str]) -> None:
    """The figure process: set up, import ``modules``, then draw what comes until told to stop."""
    init_worker(parent)
    # stopped while it draws: the figure being written removes its temporary file on the way out
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    for name in modules:
        importlib.import_module(name)
    while True:
        try:
            item = conn.recv()
        except EOFError:
            return
        if item is None:
            return
        function, args = item
        try:
            function(*args)
            conn.send(None)
        except Exception as e:  # noqa: BLE001 - the caller raises it
            conn.send(_portable(e))


def _portable(e: Exception) -> Exception:
    """``e`` as it can cross to the caller (its type where it pickles, else a RuntimeError)."""
    import pickle

    try:
        pickle.loads(pickle.dumps(e))
        return e
    except Exception:  # noqa: BLE001 - an exception that does not pickle
        text = traceback.format_exception_only(type(e), e)[-1].strip()
        return RuntimeError(f"drawing a figure: {text}")


#: Processes ``prestart`` started for the next ``take`` of the same modules, oldest first.
_SPARE: dict[tuple[str, ...], list[Drawer]] = {}


def prestart(warm: Sequence[str] = (), count: int = 1) -> Callable[[], None]:
    """Start the processes of the next ``count`` ``take(warm)`` now (a study's last runs are
    computing: a CPU is free meanwhile), those already started counted; returns what stops
    them if they are never taken (a study stopped before its page is drawn)."""
    key = tuple(warm)
    spares = _SPARE.setdefault(key, [])
    spares.extend(Drawer(warm) for _ in range(count - len(spares)))
    started = list(spares)

    def drop() -> None:
        left = _SPARE.get(key, [])
        for spare in started:
            if any(spare is d for d in left):  # not taken
                left.remove(spare)
                spare.close()
        if not left:
            _SPARE.pop(key, None)

    return drop


def take(warm: Sequence[str] = ()) -> Drawer:
    """A ``Drawer`` of these modules: the oldest one ``prestart`` started, else a new one."""
    key = tuple(warm)
    spares = _SPARE.get(key)
    if not spares:
        return Drawer(warm)
    spare = spares.pop(0)
    if not spares:
        del _SPARE[key]
    return spare


class Drawer:
    """Figures drawn in a second process (see the module doc); a context manager."""

    def __init__(self, warm: Sequence[str] = (), in_process: bool | None = None) -> None:
        self._pending: list[tuple[Callable[..., Any], tuple]] = []
        self._proc = self._conn = None
        self._sender: threading.Thread | None = None
        if in_process is None:
            in_process = cpu_count() < 2
        if not in_process:
            with contextlib.suppress(OSError):  # no process to be had: drawn here
                ctx = get_context("spawn")
                self._conn, child = ctx.Pipe()
                self._proc = ctx.Process(
                    target=_serve, args=(child, os.getpid(), (*WARM, *warm)), daemon=True
                )
                self._proc.start()
                child.close()

    def draw(self, function: Callable[..., Any], *args: Any) -> None:
        """Draw ``function(*args)`` there (here, without a process). It returns at once: the
        figure's data goes through the pipe from a thread while the process still starts."""
        if self._proc is None:
            function(*args)
            return
        self._pending.append((function, args))
        previous = self._sender

        def send() -> None:
            if previous is not None:
                previous.join()  # in order
            with contextlib.suppress(OSError):  # it died: ``wait`` draws what it had here
                self._conn.send((function, args))

        self._sender = threading.Thread(target=send, name="sgxcs-drawer-send", daemon=True)
        self._sender.start()

    def wait(self) -> None:
        """Return once every figure is drawn; the first error a drawing raised is raised here."""
        error = None
        while self._pending and self._proc is not None:
            try:
                if not self._conn.poll(0.2):
                    if not self._proc.is_alive():
                        raise EOFError
                    continue
                reply = self._conn.recv()
            except (EOFError, OSError):
                self._stop()  # it died: what it had is drawn here
                break
            self._pending.pop(0)
            if reply is not None and error is None:
                error = reply
        for function, args in self._pending:  # the process died: drawn here
            function(*args)
        self._pending.clear()
        if error is not None:
            raise error

    def _stop(self) -> None:
        """End the process: at once between figures (each is written and renamed before its
        reply, and its exit would cost a teardown of matplotlib), else through SIGTERM, so that
        the figure it is writing removes its temporary file."""
        proc, conn = self._proc, self._conn
        self._proc = self._conn = None
        if proc is None:
            return
        if self._pending and proc.is_alive():
            proc.terminate()
            proc.join(timeout=2)
        if proc.is_alive():
            proc.kill()
        proc.join()
        if self._sender is not None:  # one still blocked on the pipe fails now, and ends
            self._sender.join()
            self._sender = None
        conn.close()

    def close(self) -> None:
        """Stop the process (what it still had to draw, after an error or Ctrl-C, is dropped)."""
        self._stop()
        self._pending.clear()

    def __enter__(self) -> Drawer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
