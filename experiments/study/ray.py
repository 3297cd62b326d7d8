"""The Ray backend of the study engine (``--backend ray``): the same tasks as the local
backend, as Ray tasks on a cluster or a local instance. Ray is imported only when it is used; a
cluster address where nothing answers is refused within ``CONNECT_TIMEOUT_S``, and a local
instance's processes die with the driver (a watchdog process)."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from experiments.study.backends import Done, Task, _interrupt_says_so
from experiments.study.compute import compute_safe, reap, scratch_left
from experiments.study.workers import THREAD_VARS, cpu_count

# -- Ray --------------------------------------------------------------------------------------

#: Seconds a cluster at ``--address`` has to accept a connection before the sweep is refused
#: (Ray itself retries for many minutes, about 40 s a try, where nothing listens).
CONNECT_TIMEOUT_S = 5.0
#: How long the watchdog goes on removing the run folders of a dead driver's Ray workers.
REAP_S = 60.0
#: Ray's tries to reach a cluster's GCS once its address accepts connections (about 40 s each;
#: Ray's default is 20), so that a port that is no Ray cluster is refused within a minute. An
#: ``RAY_gcs_server_port_wait_time_s`` set in the environment is left as it is.
GCS_TRIES = 1
_GCS_TRIES_VAR = "RAY_gcs_server_port_wait_time_s"


def import_ray():
    try:
        import ray
    except ImportError as e:
        raise ValueError(
            "--backend ray needs Ray, an optional extra: pip install -e '.[ray]' "
            "(or pip install 'sgxcs[ray]')"
        ) from e
    return ray


class RayBackend:
    """Ray tasks, one CPU each, on the cluster at ``address`` (``ray start --head`` prints it),
    or on a local Ray instance that this backend starts and stops (``jobs`` CPUs), or on the Ray
    this process already initialized (left as it is, running). An ``address`` where nothing
    accepts a connection within ``connect_timeout`` seconds is refused when the backend is made.

    Where every node of the cluster is this machine, the tasks import the driver's source
    folder (put first on their path); on a cluster of other machines joined with ``address``,
    the job ships the driver's ``sgxcs``, ``envs``, ``experiments`` and ``neural`` to every node
    (Ray ``py_modules``), so every node runs the driver's code; the nodes need the dependencies
    installed (``pip install 'sgxcs[ray]'``, the same versions for byte-identical results)."""

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        jobs: int = 0,
        retries: int = 2,
        work: Callable[..., dict[str, Any]] = compute_safe,
        connect_timeout: float = CONNECT_TIMEOUT_S,
    ) -> None:
        if retries < 0:
            raise ValueError(f"--retries {retries}: expected a number >= 0")
        if importlib.util.find_spec("ray") is None:
            import_ray()  # refused now, naming the extra, before any file is written
        self.address = address
        self.connect_timeout = connect_timeout
        self._watchdog: subprocess.Popen | None = None
        if address:
            probe(address, connect_timeout)  # now: a sweep with no cluster writes nothing
        self.jobs = jobs if jobs and jobs > 0 else cpu_count()
        self.retries = retries
        self.work = work
        self.cluster: dict[str, Any] = {}

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "address": self.address,
            "retries": self.retries,
            **self.cluster,
        }

    def _connect(self, ray) -> bool:
        """Start or join Ray; True when this backend started it (and so stops it)."""
        if ray.is_initialized():  # the caller's Ray, as the caller set it up
            return False
        import logging

        options: dict[str, Any] = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.WARNING,
        }
        if not self.address:
            ray.init(address="local", num_cpus=self.jobs, **options)  # a new one, always
            self._watchdog = start_watchdog(ray.get_runtime_context().get_session_name())
            return True
        try:
            with _gcs_tries():
                ray.init(address=self.address, **options)
                if not all_local(ray):  # other machines: reconnect, shipping the driver's code
                    ray.shutdown()
                    ray.init(address=self.address, runtime_env=shipped_code(), **options)
        except (ConnectionError, RuntimeError, TimeoutError) as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ValueError(
                f"--address {self.address}: cannot join a Ray cluster there ({first}); start "
                "one with `ray start --head` and give the address it prints (a cluster with "
                "token authentication also needs RAY_AUTH_MODE=token here)"
            ) from e
        return True

    def run(self, tasks: Sequence[Task], done: Done) -> None:
        with _interrupt_says_so():
            self._run(tasks, done)

    def _run(self, tasks: Sequence[Task], done: Done) -> None:
        ray = import_ray()
        started = self._connect(ray)
        try:
            local = all_local(ray)
            resources = ray.cluster_resources()
            self.cluster = {
                "cpus": int(resources.get("CPU", 0)),
                "nodes": len(_alive(ray)),
                "code": "source folder" if local else "shipped (py_modules) or installed",
            }
            remote = ray.remote(num_cpus=1, max_retries=self.retries)(self.work)
            remote = remote.options(runtime_env=task_env(local))
            refs = {remote.remote(t.config, t.seed): t for t in tasks}
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    task = refs.pop(ref)
                    try:
                        outcome = {**ray.get(ref), "attempts": None}
                    except ray.exceptions.RayError as e:
                        text = str(e).strip().splitlines()
                        outcome = {
                            "ok": False,
                            "attempts": self.retries + 1,
                            "error": f"{type(e).__name__}: {text[0] if text else ''}",
                        }
                    done(task, outcome)
        finally:
            if started:
                ray.shutdown()
                stop_watchdog(self._watchdog)
                self._watchdog = None
            reap()  # the temporary folders of runs whose Ray worker was killed or died


_THREADS = {v: "1" for v in THREAD_VARS}


def _alive(ray) -> list[dict[str, Any]]:
    return [n for n in ray.nodes() if n.get("Alive")]


def all_local(ray) -> bool:
    """Is every node of the cluster this machine?"""
    here = ray.util.get_node_ip_address()
    return all(n.get("NodeManagerAddress") == here for n in _alive(ray))


def _source_root() -> Path:
    import experiments

    return Path(experiments.__file__).resolve().parent.parent


def task_env(local: bool) -> dict[str, Any]:
    """The runtime env of each task: one thread for numerical libraries and, on this machine,
    the driver's source folder first on the workers' path (so they run the driver's code)."""
    if not local:
        return {"env_vars": dict(_THREADS)}
    path = os.pathsep.join([str(_source_root())] + [p for p in [os.environ.get("PYTHONPATH")] if p])
    return {"env_vars": {**_THREADS, "PYTHONPATH": path}}


def shipped_code() -> dict[str, Any]:
    """The job's runtime env on a cluster of other machines: the driver's ``sgxcs``, ``envs``,
    ``experiments`` and ``neural`` uploaded to every node (Ray ``py_modules``)."""
    root = _source_root()
    return {
        "py_modules": [str(root / name) for name in ("sgxcs", "envs", "experiments", "neural")],
        "excludes": ["__pycache__", "*.nbi", "*.nbc"],
        "env_vars": dict(_THREADS),
    }


# -- the address, and the local instance's processes -------------------------------------------


def probe(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Refuse, naming it, a cluster address where nothing accepts a connection within
    ``timeout`` seconds (where Ray would retry for many minutes), or one that is no address."""
    target = _host_port(address)
    if target is None:  # another scheme: Ray's to judge
        return
    host, port = target
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as e:
        why = "no answer" if isinstance(e, TimeoutError) else (e.strerror or str(e))
        where = address if f"{host}:{port}" in address else f"{address} ({host}:{port})"
        raise ValueError(
            f"--address {where}: no Ray cluster answers there ({why} within {timeout:g} s); "
            "start one with `ray start --head` and give the address it prints"
        ) from e


def _host_port(address: str) -> tuple[str, int] | None:
    """The host and port Ray would connect to for ``address`` (``auto``: the cluster this
    machine runs; a loopback host: this machine's address, as Ray resolves it)."""
    text = address.strip()
    if text.startswith("ray://"):
        text = text[len("ray://") :]
    elif "://" in text:
        return None
    else:
        try:
            from ray._private import services

            text = services.canonicalize_bootstrap_address(text)
        except ConnectionError as e:  # "auto" and no cluster on this machine
            raise ValueError(f"--address {address}: {_first_line(e)}") from e
        except Exception:  # noqa: BLE001 - an address Ray cannot parse: refused below
            text = address.strip()
        if text is None:  # "local": a new local instance, nothing to probe
            return None
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(
            f"--address {address}: expected HOST:PORT (what `ray start --head` prints, e.g. "
            "10.0.0.1:6379) or 'auto'"
        )
    return host, int(port)


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


@contextlib.contextmanager
def _gcs_tries():
    """Ray's tries to reach a cluster's GCS bounded by ``GCS_TRIES`` while joining it."""
    if _GCS_TRIES_VAR in os.environ:
        yield
        return
    os.environ[_GCS_TRIES_VAR] = str(GCS_TRIES)
    try:
        yield
    finally:
        os.environ.pop(_GCS_TRIES_VAR, None)


def start_watchdog(session: str) -> subprocess.Popen | None:
    """Start the process that stops the local Ray instance ``session`` when this one dies.

    Ray's own processes die with the driver, but the agents the raylet starts outlive it by a
    minute or more; the watchdog (in a session of its own, so a Ctrl-C is not its) records the
    instance's processes while the driver lives and kills those left once the driver is gone,
    which it sees as the end of its stdin. Returns once it has recorded them (None: not Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    code = (
        f"import sys; sys.path.insert(0, {str(_source_root())!r}); "
        f"from experiments.study.ray import watch; watch({os.getpid()}, {session!r})"
    )
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", code],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError:  # no process to spare: the sweep runs without it
        return None
    proc.stdout.read(1)  # its first record is made (or it failed: empty)
    return proc


def stop_watchdog(proc: subprocess.Popen | None, timeout: float = 60.0) -> None:
    """Tell the watchdog that the driver is done (it kills what is left of the instance)."""
    if proc is None:
        return
    with contextlib.suppress(OSError):
        proc.stdin.close()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    proc.stdout.close()


def watch(driver: int, session: str, every: float = 0.5) -> None:
    """The watchdog's loop: record the processes of the Ray instance ``session`` (those whose
    command line names it, and their descendants) every ``every`` seconds until stdin ends, then
    kill those still there and remove the temporary folders of the runs they were doing."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    seen: dict[int, str] = {}
    seen.update(_instance(driver, session))
    os.write(1, b"1")
    while not select.select([0], [], [], every)[0] or os.read(0, 1):
        seen.update(_instance(driver, session))
    left = [pid for pid, start in seen.items() if _start_time(pid) == start]  # not a new one
    for pid in left:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 30
    while any(_running(pid, seen[pid]) for pid in left) and time.monotonic() < deadline:
        time.sleep(0.05)  # until they are gone: the folders of their runs are free then
    # a worker the records missed (started after the last one) dies once its raylet is gone,
    # freeing its run's folder a moment later: reap until none is left, for a while
    deadline = time.monotonic() + REAP_S
    while True:
        reap()
        if not scratch_left() or time.monotonic() > deadline:
            break
        time.sleep(0.2)


def _instance(driver: int, session: str) -> dict[int, str]:
    """pid -> start time of the processes of the Ray instance ``session``: the ones whose
    command line names it (started by the driver: GCS, raylet, monitors) and their descendants
    (the raylet's agents and workers, whose titles no longer name it)."""
    parents: dict[int, int] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None:
                parents[int(entry.name)] = int(stat[1])
    roots = [p for p in parents if p not in (driver, os.getpid()) and session in _cmdline(p)]
    found: set[int] = set()
    todo = list(roots)
    while todo:
        pid = todo.pop()
        if pid not in found:
            found.add(pid)
            todo.extend(c for c, parent in parents.items() if parent == pid)
    out = {}
    for pid in found - {driver, os.getpid()}:
        start = _start_time(pid)
        if start is not None:
            out[pid] = start
    return out


def _stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (state, ppid, ...), or None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rfind(")") + 2 :].split()


def _running(pid: int, start: str) -> bool:
    """Is process ``pid`` (started at ``start``) still running (a zombie has ended)?"""
    stat = _stat(pid)
    return stat is not None and stat[0] != "Z" and len(stat) > 19 and stat[19] == start


def _start_time(pid: int) -> str | None:
    stat = _stat(pid)
    return stat[19] if stat is not None and len(stat) > 19 else None


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""
