"""What every worker process of the study engine shares, local or Ray: the CPUs it may use, its
set-up (one thread for numerical libraries, die with the driver, Ctrl-C left to the driver) and
torch's one thread."""

from __future__ import annotations

import contextlib
import os
import signal
import sys

#: The numerical libraries' thread variables, set to one thread in every worker.
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def cpu_count() -> int:
    """The CPUs this process may run on (its affinity), not the machine's."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def init_worker(parent: int) -> None:
    """Worker set-up: one thread for numerical libraries, die with the parent process, and
    leave Ctrl-C to the parent (which stops the workers itself, without their tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)


def limit_torch_threads() -> None:
    """One torch thread per worker (the runs share the CPUs); torch is never imported here."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)
