"""The ``sgxcs run`` command: one config, one seed, into one folder."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _cmd_run(args: argparse.Namespace) -> int:
    from experiments.run import config as cfg
    from experiments.run import folder as runfolder
    from experiments.run.config import check_seed
    from experiments.run.execute import execute

    seed = check_seed(args.seed)
    config = cfg.load(args.config, args.set)
    out = Path(args.out) if args.out else Path("results") / config["run"]["name"] / f"seed{seed}"
    runfolder.check_output_folder(out, "--out")
    summary = execute(config, seed, out, progress=None if not args.quiet else False)
    printed = {"out": str(out), "wall_s": summary["wall_s"],
               "problems_per_s": summary["problems_per_s"], **summary["headline"]}  # fmt: skip
    if args.json:
        print(json.dumps(printed, indent=2))
    else:
        print(human_lines(config["run"]["name"], seed, summary, out))
    return 0


def human_lines(name: str, seed: int, summary: dict[str, Any], out: Path) -> str:
    """What ``sgxcs run`` prints: the run in one line, its headline figures, its folder."""
    rate = summary.get("problems_per_s")
    speed = f" ({rate:.0f}/s)" if rate else ""
    figures = dict(summary["headline"])
    macro, micro = figures.pop("final_macro", None), figures.pop("final_micro", None)
    lines = [f"{name} seed {seed}: {summary['problems']} problems in {summary['wall_s']} s{speed}",
             f"  headline: {headline_text(figures)}"]  # fmt: skip
    if macro is not None:
        lines.append(f"  final population: {macro} macro / {micro} micro")
    lines.append(f"  results: {out} (trials.csv, summary.json)")
    return "\n".join(lines)


def headline_text(headline: dict[str, Any]) -> str:
    """The headline figures as ``name value`` pairs ("never" for a figure never reached)."""
    return ", ".join(f"{key.replace('_', ' ')} {_value(v)}" for key, v in headline.items())


def _value(v: Any) -> str:
    if v is None:
        return "never"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def add_commands(sub) -> None:
    p = sub.add_parser("run", help="run one config (a benchmark or a model on the button task)")
    p.add_argument("config", help="a TOML file, or the name of a bundled config (e.g. mux11)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="output folder (default results/NAME/seedS)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value, e.g. --set task.N=1000 (repeatable)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--json",
        action="store_true",
        help="print the folder, speed and headline figures as JSON (for scripts)",
    )
    p.set_defaults(func=_cmd_run)
