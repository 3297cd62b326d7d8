"""Figures drawn in a second process (``experiments.analysis.drawer``): the same bytes as drawn
here, an error raised where the page is drawn, the figures drawn here when the process dies,
and no process left after the block, however it ends."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
from procs import children

from experiments.analysis import drawer
from experiments.analysis.drawer import Drawer
from experiments.paper import figures
from experiments.paper.results import Model, RunData

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def runs_of(keys, n=300, runs=3) -> dict[str, list[RunData]]:
    rng = np.random.default_rng(0)
    out = {}
    for k in keys:
        out[k] = [
            RunData(k, s, Path("."), problem=np.arange(1, 2 * n, 2, dtype=float),
                    steps=rng.integers(1, 9, n).astype(float),
                    reward=rng.choice([-1000.0, 1000.0], n),
                    macro=np.cumsum(rng.integers(0, 3, n)).astype(float),
                    signals=np.arange(n, dtype=float), convergence=None)  # fmt: skip
            for s in range(runs)
        ]
    return out


MODELS = [Model("a", "Model A", {}, {}), Model("b", "Model B", {}, {}), Model("c", "C", {}, {})]


def curve(metric="steps"):
    return figures.curve_figure(MODELS, runs_of("abc"), metric, 20)


def fail(path: Path) -> None:
    raise ValueError(f"{path}: cannot draw this")




def test_a_figure_drawn_there_is_the_one_drawn_here(tmp_path):
    here, there = tmp_path / "here.png", tmp_path / "there.png"
    figures.draw_curve_figure(here, curve())
    with Drawer(in_process=False) as d:
        assert d._proc is not None  # a process draws it
        d.draw(figures.draw_curve_figure, there, curve())
        d.wait()
    assert there.read_bytes() == here.read_bytes()


def test_the_paper_figures_are_the_same_with_a_drawer_or_without(tmp_path):
    runs = runs_of("abc")
    summary = {"problems": 600, "never_converged_counts_as": 601, "runs": 3, "window": 20,
               "models": {k: {"problems_to_convergence": [100, 200, None]} for k in "abc"},
               "tests": []}  # fmt: skip
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    figures.draw_all(tmp_path / "a", MODELS, runs, summary, 20)
    with Drawer(in_process=False) as d:
        figures.draw_all(tmp_path / "b", MODELS, runs, summary, 20, d)
    for name in figures.FIGURES:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_an_error_there_is_raised_here_with_its_type(tmp_path):
    with Drawer(in_process=False) as d:
        d.draw(fail, tmp_path / "x.png")
        d.draw(figures.draw_curve_figure, tmp_path / "ok.png", curve())
        with pytest.raises(ValueError, match="cannot draw this"):
            d.wait()
    assert (tmp_path / "ok.png").is_file()  # the other figures were still drawn


@linux
def test_the_figures_of_a_process_that_died_are_drawn_here(tmp_path):
    before = children()
    with Drawer(in_process=False) as d:
        os.kill(d._proc.pid, signal.SIGKILL)
        d._proc.join()
        d.draw(figures.draw_curve_figure, tmp_path / "f.png", curve())
        d.wait()
    figures.draw_curve_figure(tmp_path / "g.png", curve())
    assert (tmp_path / "f.png").read_bytes() == (tmp_path / "g.png").read_bytes()
    assert children() - before == set()


@linux
def test_no_process_is_left_after_the_block_however_it_ends(tmp_path):
    before = children()
    with pytest.raises(KeyboardInterrupt):
        with Drawer(in_process=False) as d:
            d.draw(figures.draw_curve_figure, tmp_path / "f.png", curve())
            raise KeyboardInterrupt  # Ctrl-C while it draws
    assert children() - before == set()
    assert not list(tmp_path.glob(".*.tmp"))  # a figure cut short left no temporary file
    with Drawer(in_process=False):
        pass  # nothing drawn
    assert children() - before == set()
    with Drawer(in_process=True) as d:  # one CPU: drawn at once, here
        d.draw(figures.draw_curve_figure, tmp_path / "h.png", curve())
        assert (tmp_path / "h.png").is_file() and children() - before == set()


@linux
def test_a_prestarted_process_is_the_next_ones_or_is_stopped(tmp_path):
    before = children()
    stop = drawer.prestart(("experiments.paper.figures",))
    (spare,) = children() - before
    with drawer.take(("experiments.paper.figures",)) as d:
        assert d._proc.pid == spare  # taken, not started anew
        d.draw(figures.draw_curve_figure, tmp_path / "f.png", curve())
        d.wait()
    stop()  # taken already: nothing to stop
    assert children() - before == set()
    stop = drawer.prestart(("experiments.paper.figures",))
    assert len(children() - before) == 1
    stop()  # never taken (the study stopped before its page): stopped
    assert children() - before == set()
