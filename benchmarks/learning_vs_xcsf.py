"""Learning curves of sgxcs and xcsf side by side, on the same problems and protocol.

    python benchmarks/learning_vs_xcsf.py mux6 mux11 --seeds 0 1 2 3 4
    python benchmarks/learning_vs_xcsf.py maze4 --seeds 0 1 2 3 4 --exploit-learning

Each seed runs both systems through the raw loops of ``sgxcs bench`` (``experiments.bench``):
the problems the bundled config's env draws for that seed (the problems of ``sgxcs run CONFIG
--seed S``), the config's N and length, explore and exploit alternating. sgxcs's raw loop makes the
same calls as ``sgxcs run`` (``sgxcs bench`` checks its exploit outcomes against the runner's), so
its figures are those of ``sgxcs run``. xcsf gets the parameters of ``bench.xcsf_params``.

Printed per seed and as medians: for multiplexers, the explore problems done when the last 1000
exploit problems were first all correct (``-``: never) and the final macro-classifiers / N; for
mazes, the mean steps and optimal fraction of the last 1000 exploit problems. ``--exploit-learning``
makes exploit problems learn too (xcsf's own protocol: [A] updated, no EA; sgxcs: ``learn``, GA
included, as ``--set run.exploit_learning=true`` does).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from experiments import bench


def streak(outcomes: list[float], window: int = 1000) -> int | None:
    """Explore problems done when the last ``window`` exploit problems were first all correct
    (explore and exploit alternate, explore first, so exploit j comes after j + 1 explores)."""
    run = 0
    for j, ok in enumerate(outcomes):
        run = run + 1 if ok else 0
        if run >= window:
            return j + 1
    return None


def measure(name: str, seed: int, problems: int | None, exploit_learning: bool) -> dict:
    p = bench.problem_from_config(name)
    n = 2 * (problems if problems is not None else p.explore)
    config, task, n_inputs, n_actions, (sg_loop, xf_loop) = bench.prepare(p, n, seed)
    xcs_config = bench.sgxcs_model(config, n_inputs, n_actions, seed).config
    params = bench.xcsf_params(xcs_config, seed, p.kind == "mux")
    out = {"problem": name, "seed": seed, "N": p.N, "problems": n}
    for label, make, loop in (
        ("sgxcs", lambda: bench.sgxcs_model(config, n_inputs, n_actions, seed), sg_loop),
        ("xcsf", lambda: bench.xcsf_model(params, n_inputs, n_actions), xf_loop),
    ):
        start = time.perf_counter()
        r = loop(make(), task, n, exploit_learning)
        row = {"wall_s": round(time.perf_counter() - start, 2), "macro": r.macro,
               "micro": r.micro}  # fmt: skip
        if p.kind == "mux":
            row["explore_problems_to_1000_correct"] = streak(r.exploit_outcome)
            row["macro_fraction_of_N"] = r.macro / p.N
            row["accuracy_last_1000"] = statistics.fmean(r.exploit_outcome[-1000:])
        else:
            row["mean_steps_last_1000"] = statistics.fmean(r.exploit_outcome[-1000:])
            row["optimal_fraction_last_1000"] = statistics.fmean(r.exploit_optimal[-1000:])
        out[label] = row
    return out


def median(values: list) -> float | str:
    """Median, counting None (never reached) as larger than every number."""
    xs = sorted(values, key=lambda v: (v is None, v if v is not None else 0))
    m = xs[len(xs) // 2] if len(xs) % 2 else None
    if len(xs) % 2 == 0:
        a, b = xs[len(xs) // 2 - 1], xs[len(xs) // 2]
        m = None if a is None or b is None else (a + b) / 2
    return "never" if m is None else m


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--problems", type=int, help="explore problems (default: the config's)")
    ap.add_argument("--exploit-learning", action="store_true")
    ap.add_argument("--json", help="write every row to this JSON file")
    args = ap.parse_args(argv)
    rows = []
    for name in args.configs:
        for seed in args.seeds:
            row = measure(name, seed, args.problems, args.exploit_learning)
            rows.append(row)
            print(json.dumps(row), flush=True)
    for name in args.configs:
        mine = [r for r in rows if r["problem"] == name]
        keys = [k for k in mine[0]["sgxcs"] if k not in ("wall_s", "macro", "micro")]
        for key in keys:
            sg = [r["sgxcs"][key] for r in mine]
            xf = [r["xcsf"][key] for r in mine]
            print(f"{name} {key}: sgxcs {sg} median {median(sg)} | xcsf {xf} median {median(xf)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
