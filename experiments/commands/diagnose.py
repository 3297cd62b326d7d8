"""The ``sgxcs diagnose`` command: probes of a button-task run (``experiments.diagnose``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from experiments.diagnose import diagnose, draw, summarize, write
from sgxcs.files import write_text_atomic


def _cmd_diagnose(args: argparse.Namespace) -> int:
    from experiments.run import config as cfg
    from experiments.run import folder as runfolder
    from experiments.run.config import check_seed

    config = cfg.load(args.config, args.set)
    if args.every < 1:
        raise ValueError(f"--every {args.every}: expected a positive number of problems")
    out = Path(args.out) if args.out else Path("results") / "diagnose" / config["run"]["name"]
    runfolder.check_output_folder(out, "--out")  # before the work, not after it
    for seed in args.seeds:
        check_seed(seed, "--seeds")
    runs: dict[int, list[dict]] = {}
    table = []
    for seed in args.seeds:
        rows, trials = diagnose(config, seed, args.every)
        summary = summarize(rows, trials, config["run"]["window"])
        write(out, seed, rows, summary)
        runs[seed] = rows
        table.append((seed, summary))
        if not args.quiet:
            print(f"seed {seed}: first optimal policy {_never(summary['first_optimal_policy'])}, "
                  f"{summary['relapses']} relapses (last {_never(summary['last_relapse'])}), "
                  f"converged {_never(summary['problems_to_convergence'])}")  # fmt: skip
    draw(out, runs, f"{config['run']['name']}: probes every {args.every} learning problems")
    md = ["| seed | first optimal policy | relapses | last relapse | converged (paper) |",
          "|---|---|---|---|---|"]  # fmt: skip
    md += [f"| {s} | {d['first_optimal_policy']} | {d['relapses']} | {d['last_relapse']} | "
           f"{d['problems_to_convergence']} |" for s, d in table]  # fmt: skip
    write_text_atomic(out / "diagnosis.md", "\n".join(md) + "\n")
    print(f"results: {out} (diagnosis.md, diagnostics.png; per seed diagnostics_seedS.csv, "
          "diagnosis_seedS.json)")  # fmt: skip
    return 0


def _never(problem: int | None) -> str:
    """A problem number, or "never" for a figure never reached."""
    return "never" if problem is None else str(problem)


def add_commands(sub: Any) -> None:
    p = sub.add_parser("diagnose", help="probe a button-task run: greedy policy, Q*, social "
                       "values, action-set sizes over the run")  # fmt: skip
    p.add_argument("config", help="a button-task config (TOML file or bundled name)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--every", type=int, default=10, help="probe every K learning problems")
    p.add_argument("--out", help="output folder (default results/diagnose/NAME)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_diagnose)
