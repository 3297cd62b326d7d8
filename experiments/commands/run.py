"""The ``sgxcs run`` command: one config, one seed, into one folder."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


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
    print(json.dumps({"out": str(out), "wall_s": summary["wall_s"],
                      "problems_per_s": summary["problems_per_s"],
                      **summary["headline"]}, indent=2))  # fmt: skip
    return 0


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
    p.set_defaults(func=_cmd_run)
