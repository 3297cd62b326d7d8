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

import argparse
import contextlib
import json
import os
import signal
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
from sgxcs.files import write_text_atomic

#: The paper's three models, and the reading of line 11 that works beside its literal one.
DEFAULT_MODELS = ("xcs", "sgxcs", "rbxcs", "sgxcs_terminal")
TIMING = "timing.json"


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# -- one run, in a worker process --------------------------------------------------------------


def _init_worker(parent: int) -> None:
    """Worker set-up: one thread for numerical libraries, die with the parent process, and
    leave Ctrl-C to the parent (which stops the workers itself, without their tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)


def _limit_torch_threads() -> None:
    torch = sys.modules.get("torch")  # never imported from here
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def run_one(
    config: dict[str, Any], seed: int, out: str, worker: bool = True, root: str | None = None
) -> dict[str, Any]:
    """Run ``config`` with ``seed`` into ``out`` unless it is already complete there; ``root``:
    the reproduction the run belongs to (its folder's mark says so).

    ``worker``: this is a worker process of a pool, where torch (if a model imported it) gets
    one thread, as the runs share the CPUs."""
    from experiments.run.execute import (  # imports envs, which registers the environments
        completed,
        execute,
    )

    folder = runfolder.prepare(Path(out), "run folder")
    done = completed(folder, config, seed)
    if done is not None:
        return {"skipped": True, "wall_s": done["wall_s"]}
    first, ran = [worker], [False]

    def on_trial(_trial) -> None:
        ran[0] = True
        if first[0]:  # the models are built now: a neural one may have imported torch
            first[0] = False
            _limit_torch_threads()

    if worker:
        _limit_torch_threads()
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
            with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker,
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


# -- the commands ------------------------------------------------------------------------------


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
        from experiments.commands.study import figures

        return figures(root, args)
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
