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
    from experiments.api import page_of, run_study
    from experiments.study.engine import check_folders
    from experiments.study.spec import load_spec

    spec = load_spec(args.spec, args.seeds, args.set, args.max_runs)
    out = Path(args.out) if args.out else Path("results") / "sweeps" / spec.name
    page = page_of(spec)
    check_folders(out, spec, page.kind)  # a folder it cannot write, or of another kind: now
    backend = make_backend(args)
    result = run_study(spec, out, backend, progress=not args.quiet, seeds_option=args.seeds)
    if page.name == "paper":
        from experiments.commands.printing import print_result

        print_result(out, result, args.json)
        return 0
    show(_printed(out, result["summary"], result["timing"]), args.json, spec.name)
    return 0


def show(printed: dict[str, Any], as_json: bool, name: str = "") -> None:
    """The JSON (``--json``), or a few human lines ending with the report's path."""
    if as_json:
        print(json.dumps(printed, indent=2))
        return
    runs = printed["runs"]
    head = f"sweep {name}: " if name else "sweep: "
    if "wall_s" in printed:
        head += (f"{printed['runs_computed']} runs computed, {printed['runs_skipped']} skipped, "
                 f"{printed['runs_failed']} failed in {printed['wall_s']:.1f} s; ")  # fmt: skip
    print(f"{head}{runs['done']}/{runs['total']} runs done, {len(printed['cells'])} cells")
    ref = [c for c, v in printed["cells"].items() if v.get("p_holm") is None]
    best = sorted(
        ((v["median"], c) for c, v in printed["cells"].items() if v.get("median") is not None),
        key=lambda t: t[0],
    )[:3]
    if best:
        print("  fastest medians: " + "; ".join(f"{c} {m:g}" for m, c in best))
    if ref:
        print(f"  reference: {'; '.join(ref[:3])}")
    if printed.get("map"):
        print(f"  map: {printed['map']}")
    print(f"report: {printed['report']}")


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
    if "map" in summary:
        printed["map"] = str(out / "map.md")
    printed["report"] = str(out / "report.md")
    return printed


def figures(root: Path, args: argparse.Namespace) -> int:
    """``sgxcs figures DIR`` for a sweep: the tables, figures and report from the saved runs."""
    from experiments.api import PAGES
    from experiments.run.folder import LOCK, locked
    from experiments.study.folder import read_manifest

    if getattr(args, "window", None) is not None or getattr(args, "smooth", None) is not None:
        raise ValueError("--window / --smooth: a sweep's window is each cell's run.window")
    with locked(Path(root) / LOCK, block=False):
        page = PAGES.get(read_manifest(Path(root)).get("page", "sweep"), PAGES["sweep"])
        summary = page.draw(Path(root))
    show(_printed(Path(root), summary, None), getattr(args, "json", False))
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="a grid of configs x seeds (local processes or a Ray cluster): table, statistics, "
        "figures, report",
        description="Run every cell x seed of the sweep SPEC (a TOML file, or the name of a "
        "bundled spec in experiments/sweeps/: engagement_consistency, paper, guidance_map) that "
        "is not done yet into --out, then write "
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
        help="override a config value in every cell that takes it (not an axis; the rule: "
        "experiments/study/grid.py), e.g. --set run.problems=2000 (repeatable)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=2,
        help="times a run whose worker died is started again (default 2)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_sweep)
