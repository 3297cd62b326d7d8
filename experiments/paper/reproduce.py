"""``sgxcs reproduce``, ``sgxcs compare`` and ``sgxcs figures``: the paper's section 4.

``sgxcs reproduce`` runs every model (default: the paper's XCS, SGXCS and RBXCS with Table 1's
parameters, and SGXCS and RBXCS under the "terminal" reading of line 11) ``--runs`` times, run k
with seed k, through the study engine (``experiments.study.engine``: local worker processes or a
Ray cluster, a run whose worker died retried), then computes the statistics and draws the
figures (``sgxcs figures DIR`` redraws them from the saved runs). See
``experiments.paper.results`` for the layout of the folder.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from experiments.analysis import columns
from experiments.analysis.drawer import prestart, take, warm_imports
from experiments.paper import results
from experiments.run import folder as runfolder
from experiments.run.folder import LOCK, locked  # noqa: F401  (LOCK, locked: the folder's lock)
from experiments.study import folder as layout
from experiments.study.backends import LocalBackend
from experiments.study.engine import Page, run_sweep
from experiments.study.spec import Spec
from experiments.study.workers import cpu_count
from sgxcs.files import write_text_atomic

#: The paper's three models under both readings of line 11: the literal one (the paper's) and
#: the one that works (``bootstrap_actions = "terminal"``) for the two guided models.
DEFAULT_MODELS = ("xcs", "sgxcs", "rbxcs", "sgxcs_terminal", "rbxcs_terminal")
TIMING = "timing.json"


# -- the aggregate files -----------------------------------------------------------------------


#: What drawing a reproduction's page imports here (``Page.warm``: while its last runs
#: compute), in the order the page needs them (the runs are read first, then Table 2; scipy's
#: statistics come last, for the summary's tests). This process draws no figure: matplotlib
#: loads in the figure processes only.
DRAWING = ("experiments.paper.table2", "experiments.paper.report", "scipy.stats")
#: What its figure processes import (``experiments.analysis.drawer``).
FIGURES = ("experiments.paper.figures", "experiments.analysis.plots")
#: Its figure processes (``figures.send_curves`` and ``send_convergence``): Figures 3 and 5 in
#: one, 4 and 2 in the other (~1.5 s of CPU a curve figure, ~0.3 s Figure 2), while this one
#: reads the runs, Table 2 and the statistics.
DRAWERS = 2


def warm() -> Callable[[], None]:
    """The page's ``Page.warm``: load the runs' compiled reader and import what drawing imports
    (a thread), start the figure process; what it returns stops that process if the page is
    never drawn."""
    warm_imports(DRAWING, first=columns.load_compiled)  # the runs' reader, then the modules
    return prestart(FIGURES, DRAWERS)


def redraw(
    root: Path,
    window: int | None = None,
    smooth: int | None = None,
    timing: Callable[[], dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """``summary.json``, the figures, ``table2.txt`` and ``report.md`` from the saved runs.

    ``timing``, when given, is called once everything but the report is written; what it
    returns is written to ``timing.json`` (else the one found there is used) for the report.
    The figures are drawn in two more processes (``experiments.analysis.drawer``), started
    first (or already, by ``warm``): they load matplotlib while this one reads the runs, get
    Figures 3-5 as soon as the runs are read (``figures.send_curves``) and Figure 2 once the
    summary is made; this process draws none.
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
    with contextlib.ExitStack() as stack:
        drawers = [stack.enter_context(take(FIGURES)) for _ in range(DRAWERS)]
        runs = results.load_runs(root, manifest, window)
        if not any(runs.values()):
            raise ValueError(f"{root}: no completed run yet")
        models = results.models_of(manifest)
        figures.send_curves(root, models, runs, smooth, drawers)  # drawn there from now on
        table2_text, check = table2.table2(root, manifest)
        summary = results.summarize(manifest, runs, window, smooth, check)
        write_text_atomic(root / "summary.json", json.dumps(summary, indent=2) + "\n")
        figures.send_convergence(root, models, summary, drawers[-1])
        for drawer in drawers:
            drawer.wait()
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
    """The reproduction's ``timing.json`` (the study's reader, with the fields a reproduction's
    report uses: older reproductions record ``jobs`` and no backend)."""
    return layout.read_timing(
        root,
        counts=("jobs", "runs_computed", "runs_skipped"),
        tables=(),
        top={"cpus": "count", "run_time_sum_s": "seconds", "slowest_run_s": "seconds"},
    )


def run_time_sum(root: Path, manifest: dict[str, Any]) -> tuple[float, float]:
    """Sum and maximum of the run times recorded in the verified runs' summaries."""
    times = []
    for m in manifest["models"]:
        for seed in manifest["seeds"]:
            check = runfolder.verify(results.run_dir(root, m["key"], seed), m["config"], seed)
            if check.status == "ok":
                times.append(float(check.summary["wall_s"]))
    return sum(times), max(times, default=0.0)


def _run_times(root: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    total, slowest = run_time_sum(root, manifest)
    return {"cpus": cpu_count(), "run_time_sum_s": round(total, 3),
            "slowest_run_s": round(slowest, 3)}  # fmt: skip


#: The paper's page: the engine computes a reproduction's runs, this draws its folder.
PAGE = Page(
    name="paper",
    kind="reproduction",
    draw=lambda root, timing=None: redraw(root, timing=timing),
    make_manifest=results.manifest_of,
    write_manifest=results.write_manifest,
    previous=lambda root, manifest: previous_invocations(root, manifest),
    extra_timing=_run_times,
    replaces=True,
    warm=warm,
)


def run_paper(
    spec: Spec, out: Path, backend: Any = None, progress: bool = True
) -> dict[str, Any]:
    """Run (or finish) the paper page's study ``spec`` into ``out`` through the study engine and
    draw its page; ``{"summary": ..., "timing": ...}``."""
    backend = LocalBackend() if backend is None else backend
    return run_sweep(spec, Path(out), backend, progress, page=PAGE)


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
    backend: Any = None,
    retries: int = 2,
) -> dict[str, Any]:
    """Run (or finish) a reproduction into ``out`` and write its aggregate files: the study
    ``results.paper_spec`` gives, through the engine (``backend``, default ``jobs`` local
    worker processes, a run whose worker died started again ``retries`` times)."""
    for name, v in (("runs", runs), ("problems", problems), ("window", window),
                    ("smooth", smooth)):  # fmt: skip
        if v < 1 or v > results.LIMIT:
            raise ValueError(f"--{name} {v}: expected a positive number up to {results.LIMIT}")
    spec = results.paper_spec(list(models), runs, problems, window, smooth, overrides)
    if backend is None:
        backend = LocalBackend(jobs or 0, retries)
    return run_paper(spec, Path(out), backend, progress)
