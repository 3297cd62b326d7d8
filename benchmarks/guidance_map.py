"""Where social guidance pays: a thin wrapper of the bundled study ``guidance_map``
(``experiments/sweeps/guidance_map.toml``; ``sgxcs sweep guidance_map`` runs it whole), choosing
its sizes by ``n_buttons``.

    python benchmarks/guidance_map.py                       # n_buttons 5 7 10, 10 runs each
    python benchmarks/guidance_map.py --sizes 5 7 --runs 5 --out results/map --jobs 2

The study's page writes the sweep's tables and ``OUT/map.md``, ``map.json``, ``map.png``
(``experiments.paper.guidance_map``); a rerun computes only the runs that are missing.
"""

from __future__ import annotations

import argparse
import tomllib

from experiments.api import run_study
from experiments.study.spec import parse_spec, resolve_spec_path


def spec_for(sizes: list[int] | None, runs: int, problems: int | None):
    """The bundled study with only the sizes of ``sizes`` buttons, ``runs`` seeds and, when given,
    ``problems`` per run at every size."""
    path = resolve_spec_path("guidance_map")
    data = tomllib.loads(path.read_text())
    if sizes:
        have = data["axes"]["sizes"]
        data["axes"]["sizes"] = [t for t in have if t["env"]["n_buttons"] in sizes]
        missing = set(sizes) - {t["env"]["n_buttons"] for t in have}
        if missing or not data["axes"]["sizes"]:
            raise SystemExit(f"--sizes {sorted(missing)}: not sizes of {path}")
    overrides = [f"run.problems={problems}"] if problems is not None else []
    return parse_spec(data, path, runs, overrides)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--problems", type=int, default=None,
                    help="problems per run at every size (default: the study's)")  # fmt: skip
    ap.add_argument("--jobs", type=int, default=0)
    ap.add_argument("--out", default="results/map")
    args = ap.parse_args()
    spec = spec_for(args.sizes, args.runs, args.problems)
    run_study(spec, args.out, jobs=args.jobs, seeds_option=args.runs)
    print(open(f"{args.out}/map.md").read())


if __name__ == "__main__":
    main()
