"""The report's "By model" table: a row per first-axis value, a column per combination of the
others (an excluded one left out), each entry the cell's median, converged runs and Holm p."""

from experiments.analysis.pivot import pivot_lines
from experiments.study.spec import Cell


def _cell(model, task, teacher):
    key = f"model={model},task={task},teacher={teacher}"
    return Cell(key, key, {"model": model, "task": task, "teacher": teacher}, {})


def _row(cell, median, converged, reference=False, p_holm=None, measure="problems"):
    return {"cell": cell.key, "median": median, "converged": converged, "runs": 10,
            "reference": reference, "p_holm": p_holm, "measure": measure}  # fmt: skip


def test_a_row_per_model_and_a_column_per_task_and_teacher():
    cells = [_cell("xcs", "b5", "paper"), _cell("sg", "b5", "paper"), _cell("sg", "b5", "noisy"),
             _cell("xcs", "maze", "paper"), _cell("sg", "maze", "paper")]  # fmt: skip
    optimum = "explore_problems_to_optimum"
    table = [_row(cells[0], 2080.0, 10, reference=True), _row(cells[1], 1676.0, 10, p_holm=0.0213),
             _row(cells[2], None, 3, p_holm=1.0),
             _row(cells[3], 4936.5, 10, reference=True, measure=optimum),
             _row(cells[4], 215.0, 9, p_holm=0.009, measure=optimum)]  # fmt: skip
    lines = pivot_lines(cells, table, ["model", "task", "teacher"])
    assert lines[1] == "## By model"
    head, rule, xcs, sg = lines[-4:]
    assert head == "| model | b5: paper | b5: noisy | maze: paper |"  # no (maze, noisy) cell
    assert rule == "|---|---|---|---|"
    assert xcs == "| xcs | 2080 (10/10, ref.) |  | 4936.5* (10/10, ref.) |"
    assert sg == "| sg | 1676 (10/10, p 0.021) | never (3/10, p 1) | 215* (9/10, p 0.009) |"


def test_a_study_of_one_axis_has_no_such_table():
    cells = [_cell("xcs", "b5", "paper")]
    assert pivot_lines(cells, [_row(cells[0], 1.0, 10, reference=True)], ["model"]) == []
