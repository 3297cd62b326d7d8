"""Run ``sgxcs`` command lines in forked children of one warm process, each with a time limit.

The property test of issue 9 throws many command lines at the CLI; starting a fresh interpreter
for each would spend seconds importing numba, gymnasium and torch. This process imports them
once, then, for every request line on stdin (JSON: ``argv``, ``stdout``, ``stderr`` file
paths, ``timeout`` seconds), forks a child that runs ``experiments.cli.main(argv)`` exactly as
``python -m experiments`` would (an uncaught exception prints its traceback, exit code 1), and
answers one JSON line: ``rc`` (None when killed), ``timed_out``, ``seconds``. A child still
running at its time limit is killed (SIGKILL): that is a hang, whatever code it was in.

The process is single-threaded, so forking it is safe.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _child(request: dict) -> None:
    from experiments.cli import main

    for fd, path in ((1, request["stdout"]), (2, request["stderr"])):
        f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(f, fd)
        os.close(f)
    code = 1
    try:
        code = main(request["argv"])
    except SystemExit as e:
        if isinstance(e.code, int) or e.code is None:
            code = e.code or 0
        else:
            print(e.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(int(code) & 0xFF)


def _read(path: str) -> str:
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except FileNotFoundError:
        return ""


class Sandbox:
    """The test side: start this file as a process, then ``run(argv, folder)`` a command line
    in a forked child (its stdout and stderr go to files in ``folder``); ``interrupt_on``: send
    the child SIGINT once its stdout holds that text."""

    def __init__(self, timeout: float) -> None:
        import subprocess

        self.timeout = timeout
        self.proc = subprocess.Popen(
            [sys.executable, __file__], cwd=Path(__file__).resolve().parents[1], text=True,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        )  # fmt: skip
        assert json.loads(self.proc.stdout.readline()) == {"ready": True}

    def run(self, argv: list[str], folder: Path, interrupt_on: str | None = None) -> dict:
        request = {"argv": argv, "stdout": str(folder / "stdout"),
                   "stderr": str(folder / "stderr"), "timeout": self.timeout,
                   "interrupt_on": interrupt_on}  # fmt: skip
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        reply = json.loads(self.proc.stdout.readline())
        reply["stdout"] = _read(request["stdout"])
        reply["stderr"] = _read(request["stderr"])
        return reply

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=300)


def _serve() -> None:
    # the forked children run ``main`` in this process: Ctrl-C must be a KeyboardInterrupt here,
    # even when the suite was started with SIGINT ignored (see conftest.py)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import experiments.cli  # noqa: F401  (warm: imported once, shared by every child)
    import experiments.diagnose  # noqa: F401
    import experiments.paper.reproduce  # noqa: F401
    import experiments.run.execute  # noqa: F401
    import experiments.study.engine  # noqa: F401

    with contextlib.suppress(ImportError):
        import experiments.teach.server  # noqa: F401  (aiohttp)

    with contextlib.suppress(ImportError):
        import neural.contingency  # noqa: F401
        import neural.dqn  # noqa: F401
        import neural.social  # noqa: F401
    from sgxcs.warm import warm_up

    warm_up()
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        start = time.monotonic()
        pid = os.fork()
        if pid == 0:
            _child(request)
        rc, timed_out, interrupted = None, False, False
        cue = request.get("interrupt_on")
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                rc = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() - start > request["timeout"]:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                timed_out = True
                break
            if cue and not interrupted and cue in _read(request["stdout"]):
                os.kill(pid, signal.SIGINT)  # Ctrl-C, as a person ends `sgxcs teach`
                interrupted = True
            time.sleep(0.005)
        reply = {"rc": rc, "timed_out": timed_out, "interrupted": interrupted,
                 "seconds": time.monotonic() - start}  # fmt: skip
        print(json.dumps(reply), flush=True)


if __name__ == "__main__":
    _serve()
