"""The ``sgxcs sweep`` command (and ``sgxcs figures DIR`` on a sweep's folder)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from experiments.study.backends import LocalBackend
from experiments.study.ray import RayBackend
from experiments.study.spec import MAX_RUNS


def make_backend(args: argparse.Namespace):
    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address}: only with --backend ray")
    if args.jobs < 0:
        raise ValueError(f"--jobs {args.jobs}: expected a number >= 0 (0: the number of CPUs)")
    if args.backend == "ray":
        return RayBackend(args.address, args.jobs, args.retries)
    return LocalBackend(args.jobs, args.retries)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from experiments.api import run_study
    from experiments.study.engine import check_folders
    from experiments.study.spec import load_spec

    spec = load_spec(args.spec, args.seeds, args.set, args.max_runs)
    out = Path(args.out) if args.out else Path("results") / "sweeps" / spec.name
    check_folders(out, spec)  # a folder it cannot write, or of another kind: refused now
    backend = make_backend(args)
    result = run_study(spec, out, backend, progress=not args.quiet, seeds_option=args.seeds)
    print(json.dumps(_printed(out, result["summary"], result["timing"]), indent=2))
    return 0


def _printed(out: Path, summary: dict[str, Any], timing: dict[str, Any] | None) -> dict[str, Any]:
    printed: dict[str, Any] = {"out": str(out)}
    if timing:
        printed.update(
            {k: timing[k] for k in ("wall_s", "runs_computed", "runs_failed", "runs_skipped")}
        )
    printed["runs"] = {k: v for k, v in summary["runs"].items() if k != "not_in_spec"}
    printed["cells"] = {
        c["label"]: {
            k: c.get(k) for k in ("runs", "converged", "median", "q1", "q3", "p_holm", "a12")
        }
        for c in summary["cells"]
    }
    printed["report"] = str(out / "report.md")
    return printed


def figures(root: Path, args: argparse.Namespace) -> int:
    """``sgxcs figures DIR`` for a sweep: the tables, figures and report from the saved runs."""
    from experiments.analysis.page import redraw
    from experiments.run.folder import LOCK, locked

    if getattr(args, "window", None) is not None or getattr(args, "smooth", None) is not None:
        raise ValueError("--window / --smooth: a sweep's window is each cell's run.window")
    with locked(Path(root) / LOCK, block=False):
        summary = redraw(Path(root))
    print(json.dumps(_printed(Path(root), summary, None), indent=2))
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="a grid of configs x seeds (local processes or a Ray cluster): table, statistics, "
        "figures, report",
        description="Run every cell x seed of the sweep SPEC (a TOML file, or the name of a "
        "bundled spec in experiments/sweeps/) that is not done yet into --out, then write "
        "table.csv (one row per run), cells.csv (statistics and tests against the reference "
        "cell), the figures and report.md. Started again with the same command, it computes "
        "the missing runs only.",
    )
    p.add_argument(
        "spec", help="a sweep spec (TOML) or a bundled one's name (e.g. engagement_consistency)"
    )
    p.add_argument("--out", help="output folder (default results/sweeps/NAME)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local worker processes (default) or Ray (pip install -e '.[ray]')",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=0,
        help="local: worker processes; ray without --address: CPUs of the local Ray "
        "instance it starts (default: the number of CPUs)",
    )
    p.add_argument(
        "--address",
        help="ray: a running cluster's address (what `ray start --head` "
        "prints, e.g. 10.0.0.1:6379; 'auto': the one on this "
        "machine); without it a local Ray instance is started "
        "and stopped",
    )
    p.add_argument("--seeds", type=int, help="seeds 0..N-1 instead of the spec's seeds")
    p.add_argument(
        "--max-runs",
        type=int,
        default=MAX_RUNS,
        metavar="N",
        help=f"refuse a grid of more than N runs (cells x seeds), counted before anything is "
        f"built (default {MAX_RUNS}: a larger grid is likelier a slip than a plan)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value in every cell (not an axis), e.g. "
        "--set run.problems=2000 (repeatable)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=2,
        help="times a run whose worker died is started again (default 2)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)
