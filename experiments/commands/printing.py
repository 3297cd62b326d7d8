"""What the paper's commands print: a few human lines ending with the report's path, or, with
``--json``, the summary's JSON (``sgxcs reproduce``, ``compare``, ``figures``, ``sweep paper``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def _lines(out: Path, summary: dict[str, Any], timing: dict[str, Any] | None) -> list[str]:
    """A few human lines: the runs, each model's convergence, Table 2, the report's path."""
    lines = []
    if timing:
        lines.append(f"{timing['runs_computed']} runs computed, {timing['runs_skipped']} "
                     f"skipped in {timing['wall_s']:.1f} s")  # fmt: skip
    for m in summary["models"].values():
        median = "never" if m["median"] is None else f"{m['median']:g}"
        lines.append(f"  {m['label']}: {m['converged']}/{len(m['problems_to_convergence'])} "
                     f"converged, median {median}")  # fmt: skip
    recovered = (summary["table2"] or {}).get("recovered")
    if recovered is not None:
        lines.append(f"  Table 2 recovered: {recovered}")
    lines.append(f"report: {out / 'report.md'}")
    return lines


def print_result(out: Path, result: dict[str, Any], as_json: bool = False) -> None:
    """The reproduction's outcome: a few human lines, or (``as_json``) the JSON."""
    if not as_json:
        print("\n".join(_lines(out, result["summary"], result["timing"])))
        return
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
