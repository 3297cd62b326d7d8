"""The ``sgxcs`` command: run one config, reproduce the paper, sweep a grid, redraw figures,
benchmark."""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import signal
import sys

#: The modules that add subcommands, in the order of ``sgxcs --help``: each has
#: ``add_commands(subparsers)``, which adds its parsers with ``set_defaults(func=...)``. A new
#: command is a module with that function, listed here.
COMMANDS = (
    "experiments.commands.run",  # run
    "experiments.commands.paper",  # reproduce, compare, figures
    "experiments.commands.study",  # sweep
    "experiments.commands.diagnose",  # diagnose
    "experiments.commands.bench",  # bench
    "experiments.commands.teach",  # teach (its web server loads only when run)
)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sgxcs", description="Socially Guided XCS: experiments, reproduction, benchmarks."
    )
    sub = p.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(name).add_commands(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt as e:  # Ctrl-C: one line, no traceback, the shell's code 130
        print(f"sgxcs: {str(e) or 'interrupted'}", file=sys.stderr, flush=True)
        return 130
    except (ValueError, FileNotFoundError) as e:
        print(f"sgxcs: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:  # the system refused (disk full, permissions): say so, no traceback
        print(f"sgxcs: error: {_one_line(e)}", file=sys.stderr)
        return 1
    except MemoryError:
        print("sgxcs: error: out of memory (a population, buffer or env too large?)",
              file=sys.stderr)  # fmt: skip
        return 1


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def entry() -> None:
    """The ``sgxcs`` command: ``main``, then exit with its code. After Ctrl-C (130) the process
    ends as soon as the exit handlers have run (worker pools, temporary files): the run's files
    are closed and synced already, and tearing down every module (numba, LLVM, scipy) can take
    a second more on a busy machine."""
    code = main()
    if code == 130:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C cannot cut the exit
        with contextlib.suppress(Exception):
            atexit._run_exitfuncs()
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    entry()
