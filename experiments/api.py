"""The public Python API of studies: run one from a notebook or a script, no argparse.

    from experiments.api import reproduce, run_study
    result = run_study("engagement_consistency", "results/ec", jobs=2)
    result = run_study("guidance_map", "results/map", overrides=["run.problems=3000"], seeds=2)
    paper = reproduce("results/reproduce", runs=2, problems=3000)

``run_study`` computes the missing runs of a study spec through the one study engine
(``experiments.study.engine``: local worker processes, or a Ray cluster, a run whose worker died
started again) and draws its page (a sweep's tables and figures, the paper's report, the
guidance map); a rerun computes only the runs that are missing. ``reproduce`` is the paper's
study (``sgxcs reproduce``), the same as ``run_study("paper", ...)`` with its options.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.analysis import page as sweep_page
from experiments.paper import guidance_map, results
from experiments.paper import reproduce as paper
from experiments.study.backends import LocalBackend
from experiments.study.engine import Page, run_sweep
from experiments.study.spec import MAX_RUNS, Spec, load_spec

#: The page of each ``sweep.page`` value.
PAGES: dict[str, Page] = {
    "sweep": Page("sweep", "study", sweep_page.redraw, warm=sweep_page.warm),
    "paper": paper.PAGE,
    "guidance_map": guidance_map.PAGE,
}


def page_of(spec: Spec) -> Page:
    """The page that draws ``spec``'s folder."""
    return PAGES[spec.page]


def run_study(
    spec: Spec | str | Path,
    out: str | Path,
    backend: Any = None,
    *,
    jobs: int = 0,
    retries: int = 2,
    progress: bool = False,
    seeds: int | None = None,
    overrides: list[str] | None = None,
    max_runs: int = MAX_RUNS,
    seeds_option: int | None = None,
) -> dict[str, Any]:
    """Run (or finish) the study ``spec`` (a ``Spec``, a bundled spec's name or a TOML path; then
    ``seeds``: seeds 0..seeds-1 instead of its own, ``overrides``: ``--set`` values) into
    ``out`` and draw its page; returns ``{"summary": ..., "timing": ...}``. ``backend``: a
    ``LocalBackend`` or ``RayBackend`` (default: ``jobs`` local worker processes, 0 = one per
    CPU, each run retried ``retries`` times if its worker dies)."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec, seeds, overrides, max_runs)
        seeds_option = seeds if seeds_option is None else seeds_option
    if backend is None:
        backend = LocalBackend(jobs, retries)
    return run_sweep(spec, Path(out), backend, progress, seeds_option, page=page_of(spec))


def reproduce(
    out: str | Path,
    models: list[str] | tuple[str, ...] = paper.DEFAULT_MODELS,
    runs: int = 10,
    problems: int = 20000,
    window: int = 500,
    smooth: int = 500,
    *,
    overrides: list[str] | None = None,
    backend: Any = None,
    jobs: int = 0,
    retries: int = 2,
    progress: bool = False,
) -> dict[str, Any]:
    """The paper's study (``sgxcs reproduce`` / ``compare``) into ``out``: ``models`` (bundled
    names, aliases or paths, each optionally ``MODEL:section.key=value,...``) x seeds
    0..runs-1, then Table 2, the claims, Figures 2-5 and report.md."""
    return paper.reproduce(Path(out), models, runs, problems, window, smooth, jobs, overrides,
                           progress, backend, retries)  # fmt: skip


__all__ = ["run_study", "reproduce", "page_of", "PAGES", "results"]
