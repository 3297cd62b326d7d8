"""A reproduction's page with two figure processes (``drawer.prestart(count=2)``; Figures 3-5 to
each in turn, ``figures.send_curves``, and Figure 2, ``send_convergence``): the spares are taken
oldest first, a further ``take`` starts its own, what is never taken is stopped, the figures
are the bytes drawn here, and the page's own process never loads matplotlib."""

from __future__ import annotations

import subprocess
import sys

import pytest
from procs import children
from test_page_drawer import MODELS, runs_of

from experiments.analysis import drawer
from experiments.paper import figures

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
WARM = ("experiments.paper.figures",)


@linux
def test_two_spares_are_taken_oldest_first_and_the_untaken_one_stopped(tmp_path):
    before = children()
    stop = drawer.prestart(WARM, 2)
    spares = children() - before
    assert len(spares) == 2
    first = drawer.take(WARM)
    try:
        assert first._proc.pid in spares
        assert children() - before == spares  # taken, not started anew
        stop()  # the one not taken is stopped, the taken one is left to its owner
        assert children() - before == {first._proc.pid}
        with drawer.take(WARM) as fresh:  # no spare left: a new process
            assert fresh._proc.pid not in spares
    finally:
        first.close()
    assert children() - before == set()


@linux
def test_the_figures_sent_to_two_drawers_are_the_bytes_drawn_here(tmp_path):
    runs = runs_of("abc")
    summary = {
        "problems": 600, "runs": 3, "window": 20, "never_converged_counts_as": 601,
        "models": {k: {"problems_to_convergence": [100 * (i + 1), None, 250]}
                   for i, k in enumerate("abc")},
        "tests": [{"a": "a", "b": "b", "p": 0.04, "mark": "*"},
                  {"a": "a", "b": "c", "p": None, "mark": "n.s."}],
    }  # fmt: skip
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    with drawer.Drawer(in_process=True) as d:
        figures.send_curves(tmp_path / "here", MODELS, runs, 20, [d])
        figures.send_convergence(tmp_path / "here", MODELS, summary, d)
    figures.draw_convergence(tmp_path / "fig2_direct.png", MODELS, summary)
    before = children()
    with drawer.Drawer(WARM) as a, drawer.Drawer(WARM) as b:
        assert len(children() - before) == 2
        figures.send_curves(tmp_path / "there", MODELS, runs, 20, [a, b])
        figures.send_convergence(tmp_path / "there", MODELS, summary, b)
        a.wait()
        b.wait()
    names = [figures.FIG2] + [name for name, _, _ in figures.CURVES.values()]
    for name in names:
        here, there = tmp_path / "here" / name, tmp_path / "there" / name
        assert here.read_bytes() == there.read_bytes() and here.stat().st_size > 1000
    direct = (tmp_path / "fig2_direct.png").read_bytes()
    assert direct == (tmp_path / "here" / figures.FIG2).read_bytes()
    assert children() - before == set()


def test_the_pages_own_process_loads_no_matplotlib():
    code = (
        "import sys; import experiments.paper.reproduce as r, experiments.paper.figures, "
        "experiments.paper.report, experiments.paper.table2; "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
