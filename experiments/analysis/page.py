"""A sweep's page, drawn from its saved runs: ``table.csv``, ``cells.csv``, ``contrasts.csv``
(where the spec has contrasts), ``summary.json``, the figures and ``report.md`` (also what
``sgxcs figures DIR`` does for a sweep)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.analysis import contrasts as contrast
from experiments.analysis import report
from experiments.analysis import tables as table
from experiments.analysis.columns import load_compiled
from experiments.analysis.drawer import warm_imports
from experiments.study import folder as layout
from experiments.study.spec import Cell
from sgxcs.files import write_json_atomic, write_text_atomic

SUMMARY = "summary.json"
REPORT = "report.md"
TIMING = layout.TIMING
#: What drawing a sweep's page imports (``Page.warm``: while its last runs compute): the tests'
#: statistics and matplotlib, imported only where a figure is drawn.
DRAWING = ("scipy.stats", "experiments.analysis.plots")


def warm() -> None:
    """Load the runs' compiled reader and import what the page draws with, in the background
    (``Page.warm``)."""
    warm_imports(DRAWING, first=load_compiled)


def redraw(root: Path, timing=None) -> dict[str, Any]:
    """``table.csv``, ``cells.csv``, ``summary.json``, the figures and ``report.md`` from the
    saved runs. ``timing``, when given, is called once the rest is written; what it returns
    goes to ``timing.json`` (else the one there is used) for the report."""
    from experiments.analysis import plots

    root = Path(root)
    manifest = layout.read_manifest(root)
    times = layout.read_timing(root) if timing is None else None  # every check before any write
    cells: list[Cell] = layout.cells_of(manifest)
    seeds = manifest["seeds"]
    axes: dict[str, list[Any]] = manifest["spec"]["axes"]
    run_table = table.run_rows(root, cells, seeds)
    cell_table = table.cell_rows(cells, run_table, manifest["reference"])
    table.write_csv(root / table.TABLE, table.run_columns(list(axes)), run_table)
    table.write_csv(root / table.CELLS, table.cell_columns(list(axes)), cell_table)
    contrasts = manifest["spec"].get("contrasts", [])
    contrast_table = contrast.contrast_rows(contrasts, cells, table.cell_values(cells, run_table))
    if contrasts:
        columns = contrast.contrast_columns(list(axes), contrasts)
        table.write_csv(root / contrast.CONTRASTS, columns, contrast_table)
    strays = layout.strays(root, cells, seeds)
    summary = {
        "format": "sgxcs.sweep.summary",
        "format_version": layout.FORMAT_VERSION,
        "name": manifest["spec"]["name"],
        "reference": manifest["reference"],
        "runs": {
            "total": len(cells) * len(seeds),
            "done": sum(r["status"] == "ok" for r in run_table),
            "failed": sum(r["status"] == "failed" for r in run_table),
            "missing": len(cells) * len(seeds) - len(run_table),
            "not_in_spec": strays,
        },
        "cells": cell_table,
        **({"contrasts": contrast_table} if contrasts else {}),
    }
    write_json_atomic(root / SUMMARY, summary)
    figures = plots.draw_all(root, cells, axes, cell_table, run_table) if run_table else []
    if timing is not None:
        times = timing()
        write_json_atomic(root / TIMING, times)
    text = report.write_report(root, manifest, cells, cell_table, run_table, figures, times, strays,
                               contrast_table)  # fmt: skip
    write_text_atomic(root / REPORT, text)
    return summary
