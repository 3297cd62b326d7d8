"""Profile the hot loop of ``sgxcs run`` with cProfile and print the top entries.

    python benchmarks/profile_run.py                 # mux11 and woods2, bundled configs
    python benchmarks/profile_run.py mux11 --set run.problems=20000 --top 25
    python benchmarks/profile_run.py woods2 --sort cumulative

The run goes through ``experiments.run.execute.execute`` exactly as ``sgxcs run`` does
(gymnasium env, encoder, agent, runner, trials.csv in a temporary folder). A short unprofiled
run first loads the
compiled kernels from numba's cache, so the profile shows the steady state. Compiled (numba)
kernels appear as single entries: their time is the kernel's whole time.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import tempfile
import time
from pathlib import Path


def profile(name: str, overrides: list[str], seed: int, top: int, sort: str) -> str:
    from experiments.run import config as cfg
    from experiments.run.execute import execute

    config = cfg.load(name, overrides)
    with tempfile.TemporaryDirectory(prefix="sgxcs-profile-") as tmp:
        warm = cfg.load(name, overrides + ["run.problems=50"])
        execute(warm, seed + 1, Path(tmp) / "warm", progress=False)
        start = time.perf_counter()
        execute(config, seed, Path(tmp) / "plain", progress=False)
        plain = time.perf_counter() - start
        prof = cProfile.Profile()
        start = time.perf_counter()
        prof.enable()
        summary = execute(config, seed, Path(tmp) / "profiled", progress=False)
        prof.disable()
        profiled = time.perf_counter() - start
    out = io.StringIO()
    sets = " ".join("--set " + o for o in overrides)
    rate = summary["problems"] / plain
    out.write(
        f"== sgxcs run {name} {sets} --seed {seed}: {summary['problems']} problems; "
        f"{plain:.2f} s unprofiled ({rate:,.0f} problems/s), {profiled:.2f} s profiled\n"
    )
    stats = pstats.Stats(prof, stream=out)
    stats.strip_dirs().sort_stats(sort).print_stats(top)
    return out.getvalue()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("configs", nargs="*", default=["mux11", "woods2"])
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--top", type=int, default=20)
    p.add_argument("--sort", default="tottime", help="pstats sort key (tottime, cumulative, ...)")
    args = p.parse_args(argv)
    for name in args.configs:
        print(profile(name, args.set, args.seed, args.top, args.sort))
    return 0


if __name__ == "__main__":
    sys.exit(main())
