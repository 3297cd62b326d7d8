"""The paper's figures, drawn from saved runs (PNG, matplotlib's Agg canvas, no display needed).

- Figure 2 (``fig2_convergence.png``): problems to convergence per model, one box and one dot per
  run, runs that never converged drawn at ``problems + 1``, with the pairwise Mann-Whitney marks
  (``*`` p < 0.05, ``**`` p < 0.01, ``***`` p < 0.001, ``n.s.`` otherwise).
- Figures 3-5 (``fig3_steps.png``, ``fig4_reward.png``, ``fig5_population.png``): steps,
  accumulated reward and the Task Model's macro-classifiers per test problem; each run smoothed
  by a trailing moving average over ``smooth`` test problems, then the median over runs (line) and
  the min-max band. Panels (a), (b), ... compare the first model with each other one, as the
  paper's (a) XCS vs. SGXCS, (b) XCS vs. RBXCS; for another list of three models or more, a last
  panel draws every model on one set of axes.

Every PNG is written atomically (``sgxcs.files.write_atomic``). Figures 3-5 are computed here
(``curve_figure``: plain data) and drawn by ``draw_curve_figure``, Figure 2 by
``draw_convergence_figure`` from the models' keys and labels and the summary: functions another
process runs (``experiments.analysis.drawer``; ``send_curves``, ``send_convergence``). This
module imports matplotlib only where it draws, so that a page's own process, which draws
nothing, never loads it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from experiments.analysis import stats
from experiments.analysis.drawer import Drawer

if TYPE_CHECKING:
    from experiments.paper.results import Model, RunData

FIG2 = "fig2_convergence.png"
CURVES = {
    "steps": ("fig3_steps.png", "Number of steps", "steps per test problem"),
    "reward": ("fig4_reward.png", "Accumulated reward", "reward per test problem"),
    "macro": ("fig5_population.png", "Population size", "macro-classifiers (Task Model)"),
}
FIGURES = (FIG2,) + tuple(v[0] for v in CURVES.values())


def colours(models: Sequence[Model]) -> dict[str, str]:
    return {m.key: f"C{i % 10}" for i, m in enumerate(models)}


def _matplotlib():
    """matplotlib's ``Figure`` and the PNG writer, imported where a figure is drawn."""
    from matplotlib.figure import Figure

    from experiments.analysis.plots import save_png

    return Figure, save_png


def panels(models: Sequence[Model]) -> list[tuple[str, list[Model]]]:
    """(title, models) of each panel of Figures 3-5."""
    from experiments.paper.results import PAPER_MODELS

    if len(models) == 1:
        return [(models[0].label, list(models))]
    first = models[0]
    out = [
        (f"({chr(ord('a') + i)}) {first.label} vs. {m.label}", [first, m])
        for i, m in enumerate(models[1:])
    ]
    if len(models) > 2 and tuple(m.key for m in models) != PAPER_MODELS:
        out.append((f"({chr(ord('a') + len(out))}) all models", list(models)))
    return out


def curve_band(runs: Sequence[RunData], metric: str, smooth: int):
    """x (problem numbers of the test problems) and the median / min / max band of the
    smoothed ``metric`` over runs; None when there are no runs."""
    series = [getattr(r, metric) for r in runs if getattr(r, metric).size]
    if not series:
        return None
    n = min(s.size for s in series)
    smoothed = [stats.moving_average(s[:n], smooth) for s in series]
    x = next(r.problem for r in runs if r.problem.size)[:n]
    return x, stats.band(smoothed)


def curve_figure(
    models: Sequence[Model], runs: dict[str, list[RunData]], metric: str, smooth: int
) -> dict[str, Any]:
    """What one of Figures 3-5 shows, as plain data (``draw_curve_figure`` draws it): its
    title, axis label and panels, each a title and its curves (label, colour, x, band)."""
    _, title, ylabel = CURVES[metric]
    col = colours(models)
    bands = {m.key: curve_band(runs.get(m.key, []), metric, smooth) for m in models}
    return {
        "title": f"{title}: median and min-max over runs, moving average over {smooth} test "
        "problems",
        "ylabel": ylabel,
        "panels": [
            (
                panel_title,
                [
                    (f"{m.label} ({len(runs[m.key])} runs)", col[m.key], *bands[m.key])
                    for m in members
                    if bands[m.key] is not None
                ],
            )
            for panel_title, members in panels(models)
        ],
    }


def draw_curve_figure(path: Path, figure: dict[str, Any]) -> None:
    """Draw a figure ``curve_figure`` gave into ``path``."""
    Figure, save_png = _matplotlib()
    layout = figure["panels"]
    ncols = min(len(layout), 3)
    nrows = -(-len(layout) // ncols)
    fig = Figure(figsize=(5.6 * ncols, 4.0 * nrows), layout="constrained")
    for i, (panel_title, curves) in enumerate(layout):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        for label, colour, x, band in curves:
            ax.fill_between(x, band["min"], band["max"], color=colour, alpha=0.18, lw=0)
            ax.plot(x, band["median"], color=colour, lw=1.4, label=label)
        ax.set_title(panel_title)
        ax.set_xlabel("problem (learning and test problems)")
        ax.set_ylabel(figure["ylabel"])
        ax.grid(alpha=0.3)
        if curves:
            ax.legend(fontsize=8, loc="best")
        else:
            ax.text(0.5, 0.5, "no completed run yet", ha="center", transform=ax.transAxes)
    fig.suptitle(figure["title"])
    save_png(fig, path)


def draw_curves(
    path: Path,
    models: Sequence[Model],
    runs: dict[str, list[RunData]],
    metric: str,
    smooth: int,
) -> None:
    draw_curve_figure(path, curve_figure(models, runs, metric, smooth))


def draw_convergence(path: Path, models: Sequence[Model], summary: dict[str, Any]) -> None:
    """Figure 2 into ``path``."""
    draw_convergence_figure(path, [(m.key, m.label) for m in models], summary)


def draw_convergence_figure(
    path: Path, labels: Sequence[tuple[str, str]], summary: dict[str, Any]
) -> None:
    """Figure 2 into ``path`` from the models' (key, label) pairs, in order, and the summary:
    plain data, so that another process may draw it."""
    Figure, save_png = _matplotlib()
    problems = summary["problems"]
    horizon = summary["never_converged_counts_as"]
    fig = Figure(figsize=(max(4.5, 1.6 * len(labels) + 2), 4.8), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    col = {key: f"C{i % 10}" for i, (key, _) in enumerate(labels)}  # as ``colours``
    data, positions = [], []
    for i, (key, _) in enumerate(labels):
        values = summary["models"][key]["problems_to_convergence"]
        if not values:
            continue
        v = np.array(stats.horizon_values(values, problems), dtype=float)
        data.append(v)
        positions.append(i)
        jitter = np.linspace(-0.12, 0.12, len(v)) if len(v) > 1 else np.zeros(1)
        never = np.array([x is None for x in values])
        ax.scatter(i + jitter[~never], v[~never], s=16, color=col[key], zorder=3)
        if never.any():
            ax.scatter(i + jitter[never], v[never], s=22, facecolors="none",
                       edgecolors=col[key], zorder=3)  # fmt: skip
    if data:
        ax.boxplot(data, positions=positions, widths=0.45, showfliers=False,
                   medianprops={"color": "black"})  # fmt: skip
    ax.axhline(horizon, color="grey", ls="--", lw=0.8)
    ax.text(-0.55, horizon, f"never converged: drawn at {horizon}", fontsize=7, ha="left",
            va="bottom", color="grey")  # fmt: skip
    # significance brackets, stacked above the horizon
    index = {key: i for i, (key, _) in enumerate(labels)}
    step = 0.07 * horizon
    level = horizon * 1.06
    for t in sorted(summary["tests"], key=lambda t: abs(index[t["a"]] - index[t["b"]])):
        a, b = index[t["a"]], index[t["b"]]
        ax.plot([a, a, b, b], [level, level + step / 3, level + step / 3, level], color="black",
                lw=0.8)  # fmt: skip
        p = "n/a" if t["p"] is None else f"{t['p']:.2g}"
        ax.text((a + b) / 2, level + step / 3, f"{t['mark']} (p={p})", ha="center",
                va="bottom", fontsize=8)  # fmt: skip
        level += step
    ax.set_xticks(range(len(labels)), [label for _, label in labels])
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_ylim(0, level + step * 0.3)
    ax.set_ylabel("problems to convergence")
    ax.set_title(
        f"Problems to convergence ({summary['runs']} runs; window {summary['window']})\n"
        "Mann-Whitney U: * p<0.05, ** p<0.01, *** p<0.001",
        fontsize=10,
    )
    ax.grid(axis="y", alpha=0.3)
    save_png(fig, path)


def send_curves(
    root: Path,
    models: Sequence[Model],
    runs: dict[str, list[RunData]],
    smooth: int,
    drawers: Sequence[Drawer],
) -> None:
    """Hand Figures 3-5 to the drawers, to each in turn: they need the runs only, so they go as
    soon as the runs are read, and are drawn there while this process makes Table 2 and the
    summary."""
    for i, (metric, (name, _, _)) in enumerate(CURVES.items()):
        figure = curve_figure(models, runs, metric, smooth)
        drawers[i % len(drawers)].draw(draw_curve_figure, Path(root) / name, figure)


def send_convergence(
    root: Path, models: Sequence[Model], summary: dict[str, Any], drawer: Drawer
) -> None:
    """Hand Figure 2 (the summary's) to ``drawer``."""
    labels = [(m.key, m.label) for m in models]
    drawer.draw(draw_convergence_figure, Path(root) / FIG2, labels, summary)


def draw_all(
    root: Path,
    models: Sequence[Model],
    runs: dict[str, list[RunData]],
    summary: dict[str, Any],
    smooth: int,
    drawer: Drawer | None = None,
) -> list[Path]:
    """Figures 2-5 into ``root``; returns their paths. With a ``drawer``, they are drawn in its
    process (``experiments.paper.reproduce`` spreads them over two: ``send_curves`` as soon as
    the runs are read, ``send_convergence`` once the summary is made)."""
    root = Path(root)
    out = [root / FIG2] + [root / name for name, _, _ in CURVES.values()]
    with contextlib.ExitStack() as stack:
        if drawer is None:
            drawer = stack.enter_context(Drawer(in_process=True))
        send_curves(root, models, runs, smooth, [drawer])
        send_convergence(root, models, summary, drawer)
        drawer.wait()
    return out
