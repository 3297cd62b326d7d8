"""Running a study: the missing runs through a backend, each result written as it arrives, then
its page (the tables, figures and report: ``experiments.analysis.page.redraw`` for a sweep).

Resumption: a run is done when its folder holds a complete run of its cell's config and seed whose
files match their record; those are never redone, a damaged one is redone saying so (the rule of a
reproduction, ``runfolder.resume_check``). The folder, and each run folder, is claimed
(``runfolder.claim``) before any write; a folder of another kind is refused. Only the driver writes
into the folder, each file atomically and a run's ``summary.json`` last, so a sweep killed at any
moment (even by SIGKILL; local workers die with it) leaves no half-written file under a final name,
and the same command started again computes the missing runs only. One sweep at a time writes into
a folder (a lock).

Wall time: the backend's workers start first (``backend.start()``, where it has one: they load
what a run needs while the driver checks and prepares the study), the runs go out longest
expected first (``experiments.study.schedule``), and once fewer runs are left than workers (a
CPU is free until the page is drawn) the page may prepare its drawing (``Page.warm``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.run import folder as runfolder
from experiments.run.folder import LOCK, locked, remove_stale
from experiments.study import folder as layout
from experiments.study.backends import Task
from experiments.study.schedule import longest_first
from experiments.study.spec import Spec
from experiments.study.workers import cpu_count

SUMMARY = "summary.json"
REPORT = "report.md"
TIMING = "timing.json"


@dataclass(frozen=True)
class Page:
    """What draws a study's folder, and the folder's kind: the engine computes the runs, the page
    names the folder (``kind``: its claim), writes its manifest and draws it from the saved runs
    (``draw(root, timing=finish)``). ``extra_timing(root, manifest)``: fields the page adds to
    ``timing.json`` beside the invocations. ``replaces``: a run folder holding a complete run of
    another config is redone (a reproduction rerun with other options) instead of refused."""

    name: str
    kind: str
    draw: Callable[..., dict[str, Any]]
    make_manifest: Callable[[Spec], dict[str, Any]] = layout.make_manifest
    write_manifest: Callable[[Path, dict[str, Any]], None] = layout.write_manifest
    previous: Callable[[Path, dict[str, Any]], list[dict[str, Any]]] | None = None
    extra_timing: Callable[[Path, dict[str, Any]], dict[str, Any]] | None = None
    replaces: bool = False
    #: Called once when fewer runs are left than workers (a CPU is free until the page is
    #: drawn): e.g. import what drawing imports (``experiments.analysis.drawer``); what it
    #: returns, where callable, is called once the page is drawn or the study stopped.
    warm: Callable[[], Any] | None = None


def check_cells(spec: Spec) -> None:
    """Build every cell once (no run) so that a bad value fails now, naming its cell, and not
    in each of the cell's runs."""
    from experiments.run.build import build

    for cell in spec.cells:
        try:
            run = build(cell.config, spec.seeds[0])
            run.env.close()
        except (ValueError, TypeError, KeyError) as e:
            what = f"model {cell.spec!r}" if spec.page == "paper" else f"cell {cell.label!r}"
            raise ValueError(f"{what}: {e}") from e


def pending_runs(
    root: Path, spec: Spec, log: Any = None, walls: dict[str, list[float]] | None = None
) -> tuple[list[Task], int]:
    """The runs to compute, seed by seed, every cell (the order ``longest_first`` keeps among
    runs of the same expected cost, so that a partial study of equal cells has whole grids),
    and the number already done: a run is done when ``runfolder.verify`` trusts it; a damaged
    one is said in one line through ``log`` and redone (the rule of a reproduction too).
    ``walls``, when given, gets each cell's measured loop times of its runs already done."""
    tasks, done = [], 0
    for seed in spec.seeds:
        for cell in spec.cells:
            folder = layout.run_dir(root, cell.key, seed)
            check = runfolder.resume_check(folder, cell.config, seed, log)
            if check.status == "ok":
                done += 1
                if walls is not None:
                    walls.setdefault(cell.key, []).append(float(check.summary["wall_s"]))
            else:
                tasks.append(Task(cell.key, cell.config, seed))
    return tasks, done


def check_folders(root: Path, spec: Spec, kind: str = "study") -> None:
    """Refuse, before any write, an output folder that cannot be written, or that is not of this
    ``kind`` (a study, a reproduction), or whose run folders are not its own, naming the
    folder."""
    runfolder.check_output_folder(root, "--out")
    runfolder.check_claim(root, kind)
    if (root / "runs").is_dir():
        for seed in spec.seeds:
            for cell in spec.cells:
                runfolder.check_claim(layout.run_dir(root, cell.key, seed), "run", root)


def run_sweep(
    spec: Spec,
    root: Path,
    backend: Any,
    progress: bool = True,
    seeds_option: int | None = None,
    *,
    page: Page | Callable[..., dict[str, Any]],
) -> dict[str, Any]:
    """Compute the spec's missing runs into ``root`` with ``backend``, then draw its ``page``
    (``page.draw(root, timing=finish)``, still under the folder's lock; ``finish()`` gives the
    timing record once the rest is written). A bare function is a sweep's page drawn by it."""
    if not isinstance(page, Page):
        page = Page("sweep", "study", page)
    start = time.perf_counter()
    load_start = os.getloadavg()[0]
    root = Path(root)
    cool: list[Any] = []  # what ``page.warm`` returned: called once the page is drawn
    _hook(backend, "start")  # the workers load what a run needs while this process prepares
    try:
        return _sweep(spec, root, backend, progress, seeds_option, page, (start, load_start), cool)
    finally:
        for stop in cool:
            if callable(stop):
                stop()
        _hook(backend, "close")


def _hook(backend: Any, name: str) -> None:
    """A backend's optional ``start`` (workers started early) or ``close`` (stopped if no run
    took them): the local backend has both; another backend may have neither."""
    hook = getattr(backend, name, None)
    if hook is not None:
        hook()


def _sweep(
    spec: Spec,
    root: Path,
    backend: Any,
    progress: bool,
    seeds_option: int | None,
    page: Page,
    started: tuple[float, float],
    cool: list[Any],
) -> dict[str, Any]:
    """``run_sweep``, its backend started (``started``: the clock and the load average then;
    ``cool`` gets what ``page.warm`` returns)."""
    start, load_start = started
    check_cells(spec)
    check_folders(root, spec, page.kind)  # before the lock file is written there
    root = runfolder.prepare(root, "--out")
    with locked(root / LOCK, block=False):
        check_folders(root, spec, page.kind)
        if not page.replaces:
            layout.check_conflicts(root, spec.cells, spec.seeds)
        manifest = page.make_manifest(spec)
        if page.kind == "study":
            manifest["seeds_option"] = seeds_option
        history = (page.previous or previous_invocations)(root, manifest)
        runfolder.claim(root, page.kind)  # the first write
        for d in (root, root / "configs"):
            if d.is_dir():
                remove_stale(d)
        page.write_manifest(root, manifest)
        walls: dict[str, list[float]] = {}
        tasks, skipped = pending_runs(root, spec, walls=walls)
        if not tasks:
            _hook(backend, "close")  # nothing to compute: the workers stop now
        tasks = longest_first(tasks, walls)  # the longest first: no worker idles at the end
        for t in tasks:  # a damaged or partial run leaves nothing behind
            folder = layout.run_dir(root, t.key, t.seed)
            if folder.is_dir():
                runfolder.forget(folder)
                remove_stale(folder)
        counts = {"runs_computed": 0, "runs_failed": 0, "runs_skipped": skipped}
        bar = _bar(len(tasks) + skipped, skipped) if progress else None
        labels = {c.key: c.label for c in spec.cells}
        workers = max(int(getattr(backend, "jobs", 0) or 0), 1)
        warm = [page.warm] if page.warm is not None else []

        def done(task: Task, outcome: dict[str, Any]) -> None:
            folder = layout.run_dir(root, task.key, task.seed)
            folder.mkdir(parents=True, exist_ok=True)
            runfolder.claim(folder, "run", root)
            if outcome.get("ok"):
                layout.store_run(folder, outcome["files"])
                counts["runs_computed"] += 1
            else:
                layout.store_failure(folder, task.config, task.seed, outcome)
                counts["runs_failed"] += 1
            if bar is not None:
                bar.set_postfix_str(
                    f"failed {counts['runs_failed']}; last: {labels[task.key]} seed {task.seed}",
                    refresh=False,
                )
                bar.update(1)
            left = len(tasks) - counts["runs_computed"] - counts["runs_failed"]
            if warm and left < workers:  # a worker is free until the page is drawn
                cool.append(warm.pop()())

        runs_start = time.perf_counter()
        try:
            backend.run(tasks, done)
        finally:
            if bar is not None:
                bar.close()
        runs_wall = time.perf_counter() - runs_start
        agg = time.perf_counter()
        timing: dict[str, Any] = {}

        def finish() -> dict[str, Any]:
            now = time.perf_counter()
            timing.update(counts)
            timing.update(
                {
                    "backend": backend.describe(),
                    "jobs": int(getattr(backend, "jobs", 0) or 0),
                    "cpus": cpu_count(),
                    "runs_wall_s": round(runs_wall, 3),
                    "aggregate_s": round(now - agg, 3),
                    "wall_s": round(now - start, 3),
                    "load_average": [round(load_start, 2), round(os.getloadavg()[0], 2)],
                }
            )
            extra = page.extra_timing(root, manifest) if page.extra_timing else {}
            return {**extra, "invocations": history + [timing]}

        summary = page.draw(root, timing=finish)
    return {"summary": summary, "timing": timing}


def previous_invocations(root: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """The timings of earlier sweeps into ``root`` with the same cells and seeds (a sweep resumed
    after a kill, or rerun), oldest first; a ``timing.json`` that is not what a sweep writes is
    refused naming the file and field."""
    try:
        old = layout.read_manifest(root)
    except (FileNotFoundError, ValueError):
        return []  # no sweep there yet, or a manifest the new one replaces
    same = json.loads(json.dumps(manifest))
    if (old["cells"], old["seeds"]) != (same["cells"], same["seeds"]):
        return []
    times = layout.read_timing(root)
    return list(times["invocations"]) if times is not None else []


def _bar(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc="sweep",
        unit="run",
        file=sys.stderr,
        mininterval=0.5,
        smoothing=0.1,
    )
