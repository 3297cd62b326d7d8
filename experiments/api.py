"""The public Python API of studies: run one from a notebook or a script, no argparse.

    from experiments.api import run_study
    result = run_study("engagement_consistency", "results/ec", jobs=2)

``run_study`` computes the missing runs of a study spec through the study engine (local worker
processes, or a Ray cluster) and draws its page (tables, figures, report); a rerun computes only
the runs that are missing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.analysis import page
from experiments.study.backends import LocalBackend
from experiments.study.engine import run_sweep
from experiments.study.spec import Spec, load_spec


def run_study(
    spec: Spec | str | Path,
    out: str | Path,
    backend: Any = None,
    *,
    jobs: int = 0,
    retries: int = 2,
    progress: bool = False,
    seeds_option: int | None = None,
) -> dict[str, Any]:
    """Run (or finish) the study ``spec`` (a ``Spec``, a bundled spec's name or a TOML path) into
    ``out`` and draw its page; returns ``{"summary": ..., "timing": ...}``. ``backend``: a
    ``LocalBackend`` or ``RayBackend`` (default: ``jobs`` local worker processes, 0 = one per
    CPU, each run retried ``retries`` times if its worker dies)."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    if backend is None:
        backend = LocalBackend(jobs, retries)
    return run_sweep(spec, Path(out), backend, progress, seeds_option, page=page.redraw)
