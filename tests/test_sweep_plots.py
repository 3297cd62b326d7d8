"""The figures a sweep draws are chosen by its axes (synthetic runs, no learning)."""

from __future__ import annotations

import pytest

from experiments.analysis import plots
from experiments.analysis.tables import cell_rows
from experiments.study.spec import parse_spec


def runs_of(cells, seeds=3, never_every=4):
    rows, k = [], 0
    for c in cells:
        for s in range(seeds):
            k += 1
            conv = None if k % never_every == 0 else 1000 + 37 * k
            rows.append({"cell": c.key, **c.values, "seed": s, "status": "ok",
                         "converged": conv is not None, "problems_to_convergence": conv,
                         "signals_to_convergence": None if conv is None else conv // 2,
                         "signals_total": 3000 + k, "final_steps": 2.0, "final_reward": 900.0,
                         "final_macro": 300, "wall_s": 1.0})  # fmt: skip
    return rows


def draw(tmp_path, axes, base="buttons_sgxcs_qvalue"):
    spec = parse_spec({"sweep": {"base": base, "seeds": 3}, "axes": axes}, "t.toml")
    runs = runs_of(spec.cells)
    table = cell_rows(spec.cells, runs, spec.reference)
    drawn = plots.draw_all(tmp_path, spec.cells, spec.axes, table, runs)
    names = [n for n, _ in drawn]
    for n in names:
        assert (tmp_path / n).read_bytes()[:4] == b"\x89PNG"
    return names


def test_two_numeric_axes_give_every_figure(tmp_path):
    names = draw(tmp_path, {"teacher.engagement": [1, 0.3, 0.1], "teacher.consistency": [1, 0.9]})
    assert names == [plots.CELLS_FIG, plots.HEATMAP, plots.lines_name("teacher.engagement"),
                     plots.lines_name("teacher.consistency"), plots.LOAD]  # fmt: skip


def test_one_numeric_axis_gives_lines_and_no_heatmap(tmp_path):
    names = draw(tmp_path, {"env.n_buttons": [3, 5, 7]}, base="buttons_xcs")
    assert plots.HEATMAP not in names and plots.lines_name("env.n_buttons") in names
    # signals were given: the interaction load is drawn against the only numeric axis
    assert plots.load_axis(["env.n_buttons"], {"env.n_buttons": [3, 5, 7]}) == "env.n_buttons"


def test_categorical_axes_give_a_heatmap_but_no_lines(tmp_path):
    names = draw(tmp_path, {"agent.social_mode": ["reward", "qvalue"],
                            "agent.bootstrap_prediction": ["confident", "system"],
                            "teacher.inverted": [False, True]})  # fmt: skip
    assert names == [plots.CELLS_FIG, plots.HEATMAP]


@pytest.mark.parametrize("values, numeric", [([1, 0.5], True), ([True, False], False),
                                              (["a", 1], False)])  # fmt: skip
def test_numeric_axes(values, numeric):
    assert plots.is_numeric(values) is numeric
