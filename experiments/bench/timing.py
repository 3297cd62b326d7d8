"""One benchmark problem timed end to end (raw loops of both systems, then ``sgxcs run`` itself),
and every problem of a bench with the machine it ran on."""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from experiments.bench.loops import Loop, sgxcs_maze, sgxcs_mux, summarize, xcsf_maze, xcsf_mux
from experiments.bench.problems import PROBLEMS, Problem, bench_config, maze_task, mux_task
from experiments.bench.systems import (
    sgxcs_model,
    xcsf_model,
    xcsf_model_params,
    xcsf_params,
    xcsf_version,
)
from experiments.bench.tables import PROTOCOL


def prepare(problem: Problem, n_problems: int, seed: int):
    """The config, the problem sequence and the loop functions of ``problem``."""
    config = bench_config(problem, n_problems)
    if problem.kind == "mux":
        task: Any = mux_task(config, n_problems, seed)
        n_inputs, n_actions = task.X.shape[1], 2
        loops = (sgxcs_mux, xcsf_mux)
    else:
        task = maze_task(config, n_problems, seed)
        n_inputs, n_actions = task.obs[0].shape[0], 8
        loops = (sgxcs_maze, xcsf_maze)
    return config, task, n_inputs, n_actions, loops


def run_path(config: dict[str, Any], seed: int) -> dict[str, Any]:
    """``sgxcs run`` on ``config``: env, agent and runner, writing trials.csv to a temp dir."""
    from experiments.run.execute import execute
    from experiments.run.trials import read_trials

    with tempfile.TemporaryDirectory(prefix="sgxcs-bench-") as tmp:
        start = time.perf_counter()
        summary = execute(config, seed, Path(tmp), progress=False)
        process = time.perf_counter() - start
        trials = read_trials(Path(tmp) / "trials.csv")
    return {
        "problems": summary["problems"],
        "wall_s": summary["wall_s"],
        "per_s": summary["problems"] / summary["wall_s"] if summary["wall_s"] else float("nan"),
        "with_build_s": process,
        "headline": summary["headline"],
        "exploit_optimal": [int(t["optimal"]) for t in trials if t["mode"] == "exploit"],
        "exploit_steps": [int(t["steps"]) for t in trials if t["mode"] == "exploit"],
    }


def bench_problem(
    problem: Problem,
    n_explore: int,
    seed: int,
    use_xcsf: bool,
    use_runner: bool,
    repeat: int = 1,
    log: Callable[[str], None] = lambda s: None,
) -> dict[str, Any]:
    """Time sgxcs (and xcsf) on ``problem``; ``n_explore`` explore problems, as many exploit."""
    n = 2 * n_explore
    config, task, n_inputs, n_actions, (sg_loop, xf_loop) = prepare(problem, n, seed)
    xcs_config = sgxcs_model(config, n_inputs, n_actions, seed).config
    params = xcsf_params(xcs_config, seed, problem.kind == "mux")
    result: dict[str, Any] = {"problem": problem.name, "config": problem.config, "N": problem.N,
                              "explore_problems": n_explore, "exploit_problems": n // 2,
                              "seed": seed, "repeat": repeat}  # fmt: skip

    # warm up: compiled code loads on the first call; xcsf too, for symmetry
    warm = min(n, 200)
    sg_loop(sgxcs_model(config, n_inputs, n_actions, seed + 1), task, warm)
    if use_xcsf:
        xf_loop(xcsf_model(dict(params, random_state=seed + 1), n_inputs, n_actions), task, warm)

    if use_runner:
        run_path(bench_config(problem, min(n, 40)), seed + 1)  # warm up the env and runner
    sg_runs: list[Loop] = []
    xf_runs: list[Loop] = []
    paths: list[dict[str, Any]] = []
    # each repeat times the raw loops and then the run path, so that a raw/run ratio compares
    # two timings taken moments apart (a shared machine's speed drifts over a bench)
    for r in range(repeat):
        log(f"  {problem.name}: sgxcs raw loop ({r + 1}/{repeat})")
        sg_runs.append(sg_loop(sgxcs_model(config, n_inputs, n_actions, seed), task, n))
        if use_xcsf:
            log(f"  {problem.name}: xcsf raw loop ({r + 1}/{repeat})")
            xf_runs.append(xf_loop(xcsf_model(params, n_inputs, n_actions), task, n))
        if use_runner:
            log(f"  {problem.name}: sgxcs run path ({r + 1}/{repeat})")
            paths.append(run_path(config, seed))
    result["sgxcs"] = _median_summary(problem, sg_runs)
    if use_xcsf:
        result["xcsf"] = _median_summary(problem, xf_runs)
        result["xcsf_params"] = xcsf_model_params(params, n_inputs, n_actions)
        for key in ("explore_per_s", "exploit_per_s", "alternating_per_s"):
            result[f"ratio_{key}"] = result["sgxcs"][key] / result["xcsf"][key]
    if use_runner:
        rp = sorted(paths, key=lambda r: r["per_s"])[(len(paths) - 1) // 2]  # the median run
        sg = sg_runs[0]
        if problem.kind == "mux":
            same = all(p["exploit_optimal"] == sg.exploit_optimal for p in paths)
        else:
            same = all(p["exploit_steps"] == [int(s) for s in sg.exploit_outcome] for p in paths)
        ratios = [loop.rates()["alternating_per_s"] / p["per_s"] for loop, p in zip(sg_runs, paths)]
        result["run_path"] = {
            "problems": rp["problems"],
            "wall_s": rp["wall_s"],
            "per_s": rp["per_s"],
            "per_s_all": [p["per_s"] for p in paths],
            "with_build_s": rp["with_build_s"],
            "headline": rp["headline"],
            # the median over the repeats of each raw loop's rate over its run path's
            "raw_loop_over_run_path": statistics.median(ratios),
            "raw_loop_over_run_path_all": ratios,
            "same_exploit_outcomes_as_raw_loop": same,
        }
    return result


def _median_summary(problem: Problem, runs: list[Loop]) -> dict[str, Any]:
    """The summary of the first run with each rate replaced by the median over the runs."""
    out = summarize(problem, runs[0])
    for key in ("explore_per_s", "exploit_per_s", "alternating_per_s"):
        out[key] = statistics.median(r.rates()[key] for r in runs)
        out[f"{key}_all"] = [r.rates()[key] for r in runs]
    return out


def run_bench(
    names: list[str],
    problems: int | None,
    seed: int,
    use_xcsf: bool,
    use_runner: bool,
    repeat: int = 1,
    log: Callable[[str], None] = lambda s: None,
) -> dict[str, Any]:
    results = []
    for name in names:
        p = PROBLEMS[name]
        n_explore = problems if problems is not None else p.explore
        log(f"{name}: N={p.N}, {n_explore} explore + {n_explore} exploit problems, seed {seed}")
        results.append(bench_problem(p, n_explore, seed, use_xcsf, use_runner, repeat, log))
    return {"machine": machine(), "protocol": PROTOCOL, "results": results}


def machine() -> dict[str, Any]:
    import numba

    info = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": _cpu_name(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "xcsf": xcsf_version(),
    }
    from sgxcs import __version__

    info["sgxcs"] = __version__
    return info


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
