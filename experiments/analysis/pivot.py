"""The cells of a study of two or more axes as one table: a row per value of the first axis (the
model, as a rule), a column per combination of the others, each entry the cell's median, its
converged runs and its Holm-corrected p against the reference. The table a README quotes."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

from experiments.analysis.format import num
from experiments.analysis.tables import MEASURES
from experiments.study.spec import Cell


def pivot_lines(
    cells: Sequence[Cell], cell_table: Sequence[dict[str, Any]], axes: Sequence[str]
) -> list[str]:
    """The report's "By <first axis>" section; nothing for a study of one axis. A column with
    no cell (excluded) is left out; an entry with no cell is empty."""
    if len(axes) < 2:
        return []
    rows = {r["cell"]: r for r in cell_table}
    by_values = {tuple(str(c.values[a]) for a in axes): c for c in cells}
    first = list(dict.fromkeys(str(c.values[axes[0]]) for c in cells))
    others = [list(dict.fromkeys(str(c.values[a]) for c in cells)) for a in axes[1:]]
    columns = [
        combo for combo in itertools.product(*others)
        if any((v, *combo) in by_values for v in first)
    ]  # fmt: skip
    out = ["", f"## By {axes[0]}", "",
           f"Each cell's median (* explore problems to the optimum), converged runs / runs, and "
           f"p (Holm) against its reference; a row per `{axes[0]}`, a column per "
           f"{', '.join(f'`{a}`' for a in axes[1:])}.", "",
           f"| {axes[0]} | " + " | ".join(": ".join(c) for c in columns) + " |",
           "|---|" + "---|" * len(columns)]  # fmt: skip
    for v in first:
        entries = []
        for combo in columns:
            cell = by_values.get((v, *combo))
            entries.append("" if cell is None else _entry(rows[cell.key]))
        out.append(f"| {v} | " + " | ".join(entries) + " |")
    return out


def _entry(r: dict[str, Any]) -> str:
    star = "*" if r.get("measure") == MEASURES[1] else ""
    median = "never" if r["median"] is None else num(r["median"])
    tail = ", ref." if r["reference"] else (
        "" if r.get("p_holm") is None else f", p {r['p_holm']:.2g}"
    )
    return f"{median}{star} ({r['converged']}/{r['runs']}{tail})"
