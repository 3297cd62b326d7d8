"""A grid's size and the matching of axis values, counted and compared before any cell is built;
and the one rule of where a setting (``--set``, ``[fixed]``, a table value's) applies.

The rule, for a study of several models: a setting ``section.key = value`` applies to every cell
whose config has that section (``run``, ``env`` and ``task`` always), except that an XCS
parameter (a field of ``sgxcs.config.XCSConfig``: ``N``, ``beta``, ...) that a model section does
not set itself applies there only when that section's model is an XCS (``task.N = 4000`` sizes
the XCS Task Models and leaves a Q-table or a DQN as it is). A setting that no cell takes would
change nothing and is refused, naming it. ``sgxcs reproduce``, ``compare`` and ``sweep`` use it
alike.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

#: Sections every run has (their values always apply).
ALWAYS_SECTIONS = ("run", "env", "task")
#: Sections a model fills (``model = "xcs"`` or another model's name).
MODEL_SECTIONS = ("task", "social")


def _xcs_fields() -> frozenset[str]:
    from sgxcs.config import XCSConfig

    return frozenset(f.name for f in dataclasses.fields(XCSConfig))


def takes(config: dict[str, Any], section: str, key: str) -> bool:
    """Whether the setting ``section.key`` applies to a cell of ``config`` (the module's rule)."""
    if section not in config and section not in ALWAYS_SECTIONS:
        return False
    table = config.get(section, {})
    if section in MODEL_SECTIONS and key not in table and key in _xcs_fields():
        return table.get("model", "xcs") == "xcs"
    return True


def matches(values: dict[str, Any], exclusion: dict[str, list[Any]]) -> bool:
    """Whether a cell of ``values`` is one an ``[[exclude]]`` table drops."""
    return all(same_in(values[k], vs) for k, vs in exclusion.items())


def same_in(v: Any, vs: list[Any]) -> bool:
    """``v`` is one of ``vs`` (of the same type, or an equal number: 1 and 1.0)."""
    return any(type(v) is type(w) and v == w or _num_eq(v, w) for w in vs)


def _num_eq(a: Any, b: Any) -> bool:
    nums = (int, float)
    return (
        isinstance(a, nums)
        and isinstance(b, nums)
        and not isinstance(a, bool)
        and not isinstance(b, bool)
        and a == b
    )


def check_size(
    axes: dict[str, list[Any]],
    exclude: list[dict[str, list[Any]]],
    seeds: int,
    max_runs: int,
    where: str,
) -> None:
    """Refuse a grid of more than ``max_runs`` runs (cells x seeds), counted from the axes and
    exclusions alone: before any cell is expanded or built, so that a huge grid fails at once."""
    if not isinstance(max_runs, int) or isinstance(max_runs, bool) or max_runs < 1:
        raise ValueError(f"--max-runs {max_runs!r}: expected a positive number of runs")
    upper = math.prod(len(v) for v in axes.values()) * seeds
    if upper <= max_runs:
        return
    cells, exact = grid_size(axes, exclude)
    runs = cells * seeds
    if runs <= max_runs:
        return
    size = f"{cells:,} cells x {seeds} seed{'s' if seeds != 1 else ''} = {runs:,} runs"
    size = size if exact else f"up to {size}"
    raise ValueError(
        f"{where}: the grid is {size}, more than --max-runs {max_runs:,}; shrink the axes or "
        f"the seeds, or give --max-runs {runs} to run it all"
    )


#: Exclusions counted exactly (inclusion-exclusion); with more, the size is the full product.
_EXACT_EXCLUSIONS = 16


def grid_size(axes: dict[str, list[Any]], exclude: list[dict[str, list[Any]]]) -> tuple[int, bool]:
    """The number of cells of the grid without expanding it, and whether it is exact: the
    product of the axes less the excluded cells (each intersection of exclusions is a sub-grid,
    so inclusion-exclusion counts them); past ``_EXACT_EXCLUSIONS`` exclusions, the product."""
    names = list(axes)
    total = math.prod(len(axes[a]) for a in names)
    if len(exclude) > _EXACT_EXCLUSIONS:
        return total, False
    everything = [frozenset(range(len(axes[a]))) for a in names]
    subgrids = [
        [
            frozenset(i for i, v in enumerate(axes[a]) if a not in ex or same_in(v, ex[a]))
            for a in names
        ]
        for ex in exclude
    ]

    def excluded(start: int, grid: list[frozenset]) -> int:
        count = 0
        for j in range(start, len(subgrids)):
            meet = [g & s for g, s in zip(grid, subgrids[j])]
            if all(meet):
                size = math.prod(len(m) for m in meet)
                count += size - excluded(j + 1, meet)
        return count

    return total - excluded(0, everything), True
