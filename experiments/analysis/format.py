"""Number formats shared by the reports (reproduction and sweep)."""

from __future__ import annotations

from typing import Any


def num(x: Any) -> str:
    """A number for a table: integers as such, else 4 significant digits (1 decimal from 1000)."""
    if x is None:
        return "—"
    if isinstance(x, float):
        if x.is_integer():
            return str(int(x))
        return f"{x:.1f}" if abs(x) >= 1000 else f"{x:.4g}"
    return str(x)


def p(p: float | None) -> str:
    return "—" if p is None else f"{p:.2g}"


def conv(x: int | float | None, problems: int) -> str:
    if x is None:
        return f"never (> {problems})"
    return str(int(x)) if float(x).is_integer() else f"{x:.1f}"
