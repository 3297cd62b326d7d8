"""The commands of the paper's study: ``sgxcs reproduce``, ``sgxcs compare`` and ``sgxcs figures``
(a reproduction's or a sweep's folder)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from experiments.commands.study import figures as study_figures
from experiments.paper import results
from experiments.paper.reproduce import DEFAULT_MODELS, redraw, reproduce
from experiments.run import folder as runfolder
from experiments.run.folder import LOCK, locked


def _add_run_options(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument("--runs", type=int, default=10, help="runs per model; run k uses seed k")
    p.add_argument(
        "--problems",
        type=int,
        default=20000,
        help="problems per run, learning and test alternating (default 20000)",
    )
    p.add_argument(
        "--window",
        type=int,
        default=500,
        help="convergence: the first problem at which the last WINDOW test problems "
        "were all optimal (default 500)",
    )
    p.add_argument(
        "--smooth",
        type=int,
        default=500,
        help="moving average of Figures 3-5, in test problems (default 500)",
    )
    p.add_argument(
        "--jobs", type=int, default=0, help="parallel runs (default: the number of CPUs)"
    )
    p.add_argument("--out", default=default_out, help=f"output folder (default {default_out})")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value in every model whose config has that section, "
        "e.g. --set agent.bootstrap_experience=false (repeatable)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")  # fmt: skip


def _print_result(out: Path, result: dict[str, Any]) -> None:
    summary, timing = result["summary"], result["timing"]
    print(json.dumps({
        "out": str(out),
        "wall_s": timing["wall_s"],
        "runs_computed": timing["runs_computed"],
        "runs_skipped": timing["runs_skipped"],
        "convergence": {
            m["label"]: {k: m[k] for k in ("median", "min", "max", "converged", "runs")}
            for m in summary["models"].values()
        },
        "tests": [{"a": t["a"], "b": t["b"], "p": t["p"], "mark": t["mark"], "a12": t["a12"]}
                  for t in summary["tests"]],
        "table2_recovered": (summary["table2"] or {}).get("recovered"),
        "report": str(out / "report.md"),
    }, indent=2))  # fmt: skip


def _cmd_reproduce(args: argparse.Namespace) -> int:
    out = Path(args.out)
    try:
        result = reproduce(out, args.models, args.runs, args.problems, args.window, args.smooth,
                           args.jobs, args.set, progress=not args.quiet)  # fmt: skip
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"interrupted; the completed runs in {out} are kept and the same command "
            "finishes the others"
        ) from None
    _print_result(out, result)
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    root = Path(args.dir)
    if not root.is_dir():
        what = "is not a folder" if root.exists() else "does not exist"
        raise ValueError(f"figures {root}: {what}; expected a folder written by sgxcs reproduce")
    kind, _ = runfolder.kind_of(root)
    if kind == "study":  # a sweep's folder: its own tables and figures
        return study_figures(root, args)
    if kind not in ("reproduction", None):
        raise ValueError(
            f"figures {root}: holds a {kind}, not a study or reproduction; expected a folder "
            "written by sgxcs reproduce, compare or sweep"
        )
    for name in ("window", "smooth"):
        v = getattr(args, name)
        if v is not None and (v < 1 or v > results.LIMIT):
            raise ValueError(f"--{name} {v}: expected a positive number up to {results.LIMIT}")
    with locked(root / LOCK, block=False):
        summary = redraw(root, args.window, args.smooth)
    print(json.dumps({
        "out": str(root),
        "convergence": {m["label"]: {k: m[k] for k in ("median", "min", "max", "converged")}
                        for m in summary["models"].values()},
        "report": str(root / "report.md"),
    }, indent=2))  # fmt: skip
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's experiments: XCS, SGXCS, RBXCS; statistics, Figures 2-5, Table 2",
        description="Run every model --runs times (run k with seed k), in parallel, then write "
        "summary.json, Figures 2-5, table2.txt and report.md into --out. Started again with "
        "the same command, it finishes the missing runs only.",
    )
    p.add_argument("--models", nargs="+", default=list(DEFAULT_MODELS), metavar="MODEL",
                   help="bundled config names (xcs, sgxcs, rbxcs, buttons_xcs, ...) or TOML paths, "
                        "each optionally followed by its own overrides: "
                        "MODEL:section.key=value[,section.key=value]; the first is the reference "
                        "of Figures 3-5 (default: xcs sgxcs rbxcs)")  # fmt: skip
    _add_run_options(p, "results/reproduce")
    p.set_defaults(func=_cmd_reproduce)

    c = sub.add_parser(
        "compare",
        help="run any list of models with the reproduction's statistics and figures",
        description="`sgxcs reproduce --models MODEL...` with the models as arguments.",
    )
    c.add_argument("models", nargs="+", metavar="MODEL",
                   help="as reproduce --models; the first is the reference")  # fmt: skip
    _add_run_options(c, "results/compare")
    c.set_defaults(func=_cmd_reproduce)

    f = sub.add_parser(
        "figures",
        help="redraw summary.json, Figures 2-5, table2.txt and report.md of a reproduction folder "
        "(or the tables, figures and report of a sweep's folder)",
        description="Recompute every aggregate file of DIR from its saved runs (nothing is "
        "rerun). --window / --smooth re-analyse with another convergence or smoothing window.",
    )
    f.add_argument("dir", help="a folder written by sgxcs reproduce")
    f.add_argument(
        "--window", type=int, default=None, help="convergence window (default: the reproduction's)"
    )
    f.add_argument("--smooth", type=int, default=None,
                   help="moving-average window (default: the reproduction's)")  # fmt: skip
    f.set_defaults(func=_cmd_figures)
