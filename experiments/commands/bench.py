"""The ``sgxcs bench`` command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments.bench.learning import json_default
from experiments.bench.problems import PROBLEMS
from experiments.bench.systems import xcsf_version
from experiments.bench.tables import PROTOCOL, format_tables
from experiments.bench.timing import run_bench
from sgxcs.files import write_json_atomic

#: The first paragraph of the bench's doc (``experiments.bench``).
_DESCRIPTION = (
    "Problems per second of sgxcs's XCS on the 6-, 11- and 20-multiplexer and Woods2, side by "
    "side with xcsf (the C-core XCSF library on PyPI) when it is installed."
)


def parse_only(values: list[str] | None) -> list[str]:
    if not values:
        return list(PROBLEMS)
    names = [n.strip() for v in values for n in v.split(",") if n.strip()]
    unknown = [n for n in names if n not in PROBLEMS]
    if unknown:
        raise ValueError(f"--only {unknown}: unknown problem; expected some of {list(PROBLEMS)}")
    return names


def _cmd_bench(args: argparse.Namespace) -> int:
    if args.learning:  # the learning comparison (experiments.bench.learning)
        from experiments.bench import learning

        return learning.run(args)
    names = parse_only(args.only)
    if args.problems is not None and args.problems < 1:
        raise ValueError(f"--problems {args.problems}: expected a positive number")
    if args.repeat < 1:
        raise ValueError(f"--repeat {args.repeat}: expected a positive number")
    if args.seed < 0:
        raise ValueError(f"--seed {args.seed}: expected an integer >= 0")
    if args.json:  # refused now, not after the whole benchmark has run
        json_target(Path(args.json))
    use_xcsf = not args.no_xcsf and xcsf_version() is not None
    log = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    if not args.no_xcsf and not use_xcsf:
        log("xcsf is not installed (pip install 'sgxcs[bench]'): timing sgxcs alone")
    report = run_bench(names, args.problems, args.seed, use_xcsf, not args.no_run, args.repeat,
                       log)  # fmt: skip
    m = report["machine"]
    print(f"sgxcs {m['sgxcs']} | xcsf {m['xcsf'] or 'not installed'} | python {m['python']} | "
          f"numba {m['numba']} | {m['processor']} ({m['cpus']} cpus)")  # fmt: skip
    print(format_tables(report["results"]))
    print()
    print(PROTOCOL)
    if args.json:
        path = Path(args.json)
        write_json_atomic(path, report, default=json_default)
        print(f"wrote {path}")
    return 0


def json_target(path: Path) -> None:
    """Refuse a ``--json`` path that cannot take a file: a folder, or under a file or a folder
    that cannot be written (``experiments.run.folder.check_output_file``; nothing is created)."""
    from experiments.run.folder import check_output_file

    check_output_file(path, "--json")


def add_commands(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="problems per second on mux6/11/20 and Woods2, beside xcsf when installed",
        description=_DESCRIPTION,
    )
    p.add_argument("--problems", type=int, default=None,
                   help="explore problems per benchmark (as many exploit problems alternate "
                        "with them); default per problem: "
                        + ", ".join(f"{k} {v.explore}" for k, v in PROBLEMS.items()))  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", action="append", metavar="NAME",
                   help=f"run only these problems (repeatable or comma-separated): "
                        f"{', '.join(PROBLEMS)}")  # fmt: skip
    p.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="time each raw loop this many times (fresh models); report the median",
    )
    p.add_argument("--json", metavar="PATH", help="write every number to this JSON file")
    p.add_argument("--no-xcsf", action="store_true", help="do not run xcsf even if installed")
    p.add_argument("--no-run", action="store_true", help="skip the `sgxcs run` path timing")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    from experiments.bench import learning

    learning.add_arguments(p)
    p.set_defaults(func=_cmd_bench)
