"""``sgxcs reproduce``, ``sgxcs compare`` and ``sgxcs figures``: the paper's section 4.

``sgxcs reproduce`` runs every model (default: the paper's XCS, SGXCS and RBXCS with Table 1's
parameters) ``--runs`` times, run k with seed k, in parallel worker processes, then computes the
statistics and draws the figures (``sgxcs figures DIR`` redraws them from the saved runs). See
``experiments.paper.results`` for the layout of the output folder.

Resumption: a completed run (its ``summary.json`` present, of the same config and seed, and
every file of the run matching the size and SHA-256 recorded there; see
``experiments.run.folder``) is never redone; a partial or damaged one is redone from the start,
saying which file was at fault (runs are deterministic, so a rerun of the same command gives
byte-identical ``trials.csv`` files). Every file is written under a temporary name and renamed,
so a reproduction killed at any moment (even by SIGKILL) leaves no half-written file under a
final name, and the same command started again finishes the missing runs only. Workers die with
the process that started them (Linux), and each run holds a lock on its folder, so a run is
never written by two processes at once. Ctrl-C stops the workers at once (exit code 130). The
folder is claimed as a reproduction, and each run folder as its own (``runfolder.claim``), before
any write: a study, a run or a teaching session given as ``--out`` is refused by name, and
``sgxcs figures`` refuses a folder that is neither a study nor a reproduction.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from experiments.paper import results
from experiments.run import folder as runfolder
from experiments.run.folder import LOCK, locked, remove_stale  # noqa: F401  (LOCK, locked: re-exported)
from experiments.study.workers import cpu_count, init_worker, limit_torch_threads
from sgxcs.files import write_text_atomic

#: The paper's three models, and the reading of line 11 that works beside its literal one.
DEFAULT_MODELS = ("xcs", "sgxcs", "rbxcs", "sgxcs_terminal")
TIMING = "timing.json"


# -- one run, in a worker process --------------------------------------------------------------


def run_one(
    config: dict[str, Any], seed: int, out: str, worker: bool = True, root: str | None = None
) -> dict[str, Any]:
    """Run ``config`` with ``seed`` into ``out`` unless it is already complete there; ``root``:
    the reproduction the run belongs to (its folder's mark says so).

    ``worker``: this is a worker process of a pool, where torch (if a model imported it) gets
    one thread, as the runs share the CPUs."""
    # imports envs, which registers the environments
    from experiments.run.execute import completed, execute

    folder = runfolder.prepare(Path(out), "run folder")
    done = completed(folder, config, seed)
    if done is not None:
        return {"skipped": True, "wall_s": done["wall_s"]}
    first, ran = [worker], [False]

    def on_trial(_trial) -> None:
        ran[0] = True
        if first[0]:  # the models are built now: a neural one may have imported torch
            first[0] = False
            limit_torch_threads()

    if worker:
        limit_torch_threads()
    # execute locks the folder (waiting for another writer), checks it again and runs
    summary = execute(config, seed, folder, progress=False, on_trial=on_trial, wait=True,
                      replace=True, log=lambda message: None,
                      part_of=None if root is None else Path(root))  # fmt: skip
    return {"skipped": not ran[0], "wall_s": summary["wall_s"]}


def _cost(model: results.Model) -> int:
    """Rough relative cost of a run, to start the slow runs first (for a balanced pool)."""
    kind = model.config.get("teacher", {}).get("kind", "none")
    return model.config["run"]["problems"] * (3 if kind != "none" else 1)


def run_all(
    root: Path, models: list[results.Model], seeds: list[int], jobs: int, progress: bool
) -> dict[str, Any]:
    """Every missing run, ``jobs`` at a time; returns counts and times."""
    pending, skipped = [], 0
    for m in models:
        for seed in seeds:
            d = results.run_dir(root, m.key, seed)
            check = runfolder.resume_check(d, m.config, seed)
            if check.status == "ok":
                skipped += 1
                continue
            pending.append((m, seed, d))
    pending.sort(key=lambda t: -_cost(t[0]))  # stable: model order, then seed order
    jobs = max(1, min(jobs, len(pending))) if pending else jobs
    bar = None
    if progress and pending:
        from tqdm import tqdm

        bar = tqdm(total=len(pending), desc="runs", unit="run", file=sys.stderr, mininterval=0.5)
    computed = 0

    def finished(m: results.Model, seed: int, result: dict[str, Any]) -> None:
        nonlocal computed, skipped
        computed += not result["skipped"]
        skipped += result["skipped"]
        if bar is not None:
            bar.set_postfix_str(f"{m.label} seed {seed}: {result['wall_s']:.1f} s", refresh=False)
            bar.update(1)

    start = time.perf_counter()
    try:
        if jobs == 1 or not pending:
            for m, seed, d in pending:
                finished(m, seed, run_one(m.config, seed, str(d), False, str(root)))
        else:
            ctx = get_context("spawn")
            with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=init_worker,
                                     initargs=(os.getpid(),)) as pool:  # fmt: skip
                futures = {
                    pool.submit(run_one, m.config, seed, str(d), True, str(root)): (m, seed)
                    for m, seed, d in pending
                }
                try:
                    todo = set(futures)
                    while todo:
                        done, todo = wait(todo, return_when=FIRST_COMPLETED)
                        for f in done:
                            finished(*futures[f], f.result())
                except BaseException:
                    workers = list((pool._processes or {}).values())
                    pool.shutdown(wait=False, cancel_futures=True)
                    for w in workers:  # a running run would go on to its end otherwise
                        with contextlib.suppress(Exception):
                            w.terminate()
                    raise
    finally:
        if bar is not None:
            bar.close()
    return {
        "jobs": jobs,
        "runs_computed": computed,
        "runs_skipped": skipped,
        "runs_wall_s": round(time.perf_counter() - start, 3),
    }


# -- the aggregate files -----------------------------------------------------------------------


def redraw(
    root: Path,
    window: int | None = None,
    smooth: int | None = None,
    timing: Callable[[], dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """``summary.json``, the figures, ``table2.txt`` and ``report.md`` from the saved runs.

    ``timing``, when given, is called once everything but the report is written; what it
    returns is written to ``timing.json`` (else the one found there is used) for the report.
    """
    from experiments.paper import figures, report, table2

    root = Path(root)
    manifest = results.read_manifest(root)
    stored = read_timing(root) if timing is None else None  # every check before any write
    window = manifest["window"] if window is None else window
    smooth = manifest["smooth"] if smooth is None else smooth
    for name, v in (("window", window), ("smooth", smooth)):
        if v < 1 or v > results.LIMIT:
            raise ValueError(f"--{name} {v}: expected a positive number up to {results.LIMIT}")
    runs = results.load_runs(root, manifest, window)
    if not any(runs.values()):
        raise ValueError(f"{root}: no completed run yet")
    table2_text, check = table2.table2(root, manifest)
    summary = results.summarize(manifest, runs, window, smooth, check)
    write_text_atomic(root / "summary.json", json.dumps(summary, indent=2) + "\n")
    figures.draw_all(root, results.models_of(manifest), runs, summary, smooth)
    write_text_atomic(root / table2.TABLE2, table2_text)
    times = stored
    if timing is not None:
        times = timing()
        write_text_atomic(root / TIMING, json.dumps(times, indent=2) + "\n")
    text = report.write_report(root, manifest, summary, times, table2_text)
    write_text_atomic(root / report.REPORT, text)
    return summary


def previous_invocations(root: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """The timings of the earlier `sgxcs reproduce` calls into ``root`` for the same manifest
    (a reproduction resumed after a kill, or rerun), oldest first; none for another manifest.
    A ``timing.json`` that is not what a reproduction writes is refused naming the field."""
    try:
        if results.read_manifest(root) != json.loads(json.dumps(manifest)):
            return []
    except (FileNotFoundError, ValueError):
        return []  # no reproduction there yet, or a manifest the new one replaces
    times = read_timing(root)
    return list(times["invocations"]) if times is not None else []


def read_timing(root: Path) -> dict[str, Any] | None:
    """The reproduction's ``timing.json`` (None when there is none), every field the report
    uses checked: a value out of type, missing or not finite is refused naming the file and
    the field."""
    path = Path(root) / TIMING
    times = runfolder.read_record(path)
    if times is None:
        return None
    calls = runfolder.need(times, "invocations", "list", path)
    for k, t in enumerate(calls):
        where = f"invocations[{k}]."
        if not isinstance(t, dict):
            raise ValueError(f"{path}: invocations[{k}]={t!r:.60}; expected a table")
        for key in ("jobs", "runs_computed", "runs_skipped"):
            runfolder.need(t, key, "count", path, where)
        for key in ("wall_s", "aggregate_s"):
            runfolder.need(t, key, "seconds", path, where)
        load = runfolder.need(t, "load_average", "list", path, where)
        if len(load) != 2 or not all(runfolder.is_number(x) for x in load):
            raise ValueError(f"{path}: {where}load_average={load!r}; expected two numbers")
    runfolder.need(times, "cpus", "count", path)
    for key in ("run_time_sum_s", "slowest_run_s"):
        runfolder.need(times, key, "seconds", path)
    return times


def run_time_sum(root: Path, manifest: dict[str, Any]) -> tuple[float, float]:
    """Sum and maximum of the run times recorded in the verified runs' summaries."""
    times = []
    for m in manifest["models"]:
        for seed in manifest["seeds"]:
            check = runfolder.verify(results.run_dir(root, m["key"], seed), m["config"], seed)
            if check.status == "ok":
                times.append(float(check.summary["wall_s"]))
    return sum(times), max(times, default=0.0)


def check_buildable(models: list[results.Model]) -> None:
    """Build every model's run once (seed 0, nothing run) so that a value only its model can
    refuse (``task.N=1`` on a task with 6 actions) is refused before any folder is written,
    naming the model."""
    from experiments.run.build import build

    for m in models:
        try:
            build(m.config, 0).env.close()
        except ValueError as e:
            raise ValueError(f"model {m.spec!r}: {e}") from None


def check_folders(root: Path, models: list[results.Model], runs: int) -> None:
    """Refuse, before any write, a folder that is not a reproduction (a study, a run, a
    teaching session) or whose run folders are not its own, naming the folder."""
    runfolder.check_output_folder(root, "--out")
    runfolder.check_claim(root, "reproduction")
    for m in models:
        for seed in range(runs):
            runfolder.check_claim(results.run_dir(root, m.key, seed), "run", root)


def reproduce(
    out: Path,
    models: list[str] | tuple[str, ...] = DEFAULT_MODELS,
    runs: int = 10,
    problems: int = 20000,
    window: int = 500,
    smooth: int = 500,
    jobs: int | None = None,
    overrides: list[str] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or finish) a reproduction into ``out`` and write its aggregate files."""
    start = time.perf_counter()
    load_start = os.getloadavg()[0]
    for name, v in (("runs", runs), ("problems", problems), ("window", window),
                    ("smooth", smooth)):  # fmt: skip
        if v < 1 or v > results.LIMIT:
            raise ValueError(f"--{name} {v}: expected a positive number up to {results.LIMIT}")
    overrides = list(overrides or [])
    resolved = results.resolve_models(list(models), problems, window, overrides)
    for o in overrides:
        section = o.split("=", 1)[0].split(".", 1)[0].strip()
        if not any(section in m.config for m in resolved):
            raise ValueError(f"--set {o!r}: no model has a [{section}] section")
    check_buildable(resolved)
    check_folders(Path(out), resolved, runs)  # before the lock file is written there
    root = runfolder.prepare(Path(out), "--out")
    with locked(root / LOCK, block=False):
        check_folders(root, resolved, runs)
        runfolder.claim(root, "reproduction")  # the first write
        remove_stale(root)
        if (root / "configs").is_dir():
            remove_stale(root / "configs")
        manifest = results.make_manifest(resolved, runs, problems, window, smooth, overrides)
        history = previous_invocations(root, manifest)
        results.write_manifest(root, manifest)
        jobs = cpu_count() if not jobs or jobs < 1 else jobs
        counts = run_all(root, resolved, manifest["seeds"], jobs, progress)
        agg = time.perf_counter()
        timing: dict[str, Any] = {}

        def finish() -> dict[str, Any]:
            total, slowest = run_time_sum(root, manifest)
            now = time.perf_counter()
            timing.update(counts)
            timing.update({"aggregate_s": round(now - agg, 3), "wall_s": round(now - start, 3)})
            timing["load_average"] = [round(load_start, 2), round(os.getloadavg()[0], 2)]
            return {
                "cpus": cpu_count(),
                "run_time_sum_s": round(total, 3),
                "slowest_run_s": round(slowest, 3),
                "invocations": history + [timing],
            }

        summary = redraw(root, timing=finish)
    return {"summary": summary, "timing": timing}
