"""A study over several tasks (issue 21): a model named by a pattern (``{task}_sgxcs_terminal``)
filled from a table axis's ``configs``, the table values' ``name``, the bundled
``guidance_tasks`` spec, and the tables' optimum measure and metrics of teaching."""

from __future__ import annotations

import csv
import json

import pytest

from experiments.analysis.contrasts import contrast_pairs
from experiments.analysis.tables import MEASURES, cell_rows, teaching_fields
from experiments.cli import main
from experiments.study.models import config_name, fill_model, model_value_text
from experiments.study.spec import load_spec, parse_spec

TASKS = [
    {"name": "buttons5", "configs": "buttons"},
    {"name": "buttons7", "configs": "buttons", "env": {"n_buttons": 7}},
    {"name": "maze5"},
]


def tasks_spec(**extra):
    data = {
        "sweep": {"models": ["{task}_xcs", "{task}_sgxcs_terminal"], "seeds": 2},
        "axes": {"task": TASKS},
        **extra,
    }
    return parse_spec(data, "t.toml")


def test_a_pattern_loads_each_tasks_own_config():
    s = tasks_spec()
    got = {c.key: (c.config["run"]["env"], c.config.get("env"), c.config["task"]["preset"])
           for c in s.cells}  # fmt: skip
    assert got == {
        "model=xcs,task=buttons5": ("sgxcs/ButtonPress-v0", {"n_buttons": 5}, "najar2015"),
        "model=xcs,task=buttons7": ("sgxcs/ButtonPress-v0", {"n_buttons": 7}, "najar2015"),
        "model=xcs,task=maze5": ("sgxcs/Maze5-v0", None, "butz_wilson"),
        "model=sgxcs_terminal,task=buttons5": ("sgxcs/ButtonPress-v0", {"n_buttons": 5},
                                               "najar2015"),
        "model=sgxcs_terminal,task=buttons7": ("sgxcs/ButtonPress-v0", {"n_buttons": 7},
                                               "najar2015"),
        "model=sgxcs_terminal,task=maze5": ("sgxcs/Maze5-v0", None, "butz_wilson"),
    }  # fmt: skip
    maze = s.cell("model=sgxcs_terminal,task=maze5").config
    assert maze["teacher"]["kind"] == "oracle" and maze["run"]["problems"] == 12000
    assert s.cell("model=xcs,task=buttons7").label == "xcs, task=buttons7"


def test_pattern_texts_and_fills():
    tables = {"task": {"maze5": {}, "buttons7": {"configs": "buttons", "env.n_buttons": 7}}}
    assert fill_model("{task}_sgxcs", {"task": "maze5"}, tables) == "maze5_sgxcs"
    assert fill_model("{task}_sgxcs", {"task": "buttons7"}, tables) == "buttons_sgxcs"
    assert fill_model("buttons_xcs", {"task": "maze5"}, tables) == "buttons_xcs"
    assert model_value_text("{task}_sgxcs_terminal") == "sgxcs_terminal"
    assert model_value_text("{task}_xcs:task.N=400") == "xcs+task.N=400"
    assert model_value_text("xcs") == "buttons_xcs"  # a plain name: its config's, as before
    with pytest.raises(ValueError, match=r"\{size\} names no axis of tables"):
        fill_model("{size}_xcs", {"task": "maze5"}, tables)
    # the plain benchmark configs answer to <task>_xcs too
    assert config_name("maze5_xcs") == ("maze5", []) and config_name("woods2_xcs")[0] == "woods2"


@pytest.mark.parametrize(
    "tasks, named",
    [
        ([{"name": "a b"}], "expected a word"),
        ([{"name": 3}], "expected a word"),
        ([{"name": "x"}, {"name": "x", "env": {"n_buttons": 7}}], "lists 'x' twice"),
        ([{"configs": "nope"}], "not found"),
    ],
)
def test_bad_table_words_are_refused_by_name(tasks, named):
    with pytest.raises((ValueError, FileNotFoundError)) as e:
        parse_spec({"sweep": {"models": ["{task}_xcs"]}, "axes": {"task": tasks}}, "t.toml")
    assert named in str(e.value)


def test_a_pattern_without_its_axis_is_refused():
    with pytest.raises(ValueError, match=r"\{task\} names no axis of tables"):
        parse_spec({"sweep": {"models": ["{task}_xcs"]}, "axes": {"run.problems": [100]}}, "t")


def test_a_named_table_value_may_set_nothing_and_exclusions_match_names():
    s = tasks_spec(
        **{"exclude": [{"model": "{task}_sgxcs_terminal", "task": "buttons7"}]},
    )
    assert "model=sgxcs_terminal,task=buttons7" not in [c.key for c in s.cells]
    assert len(s.cells) == 5


def test_the_bundled_guidance_tasks_spec():
    s = load_spec("guidance_tasks")
    assert s.seeds == list(range(10)) and len(s.cells) == 66
    keys = [c.key for c in s.cells]
    # every cell is tested against XCS of its own task with the paper's teacher
    for c in s.cells:
        ref = s.cell(s.reference[c.key])
        assert ref.values["model"] == "{task}_xcs" and ref.values["teacher"] == "paper"
        assert ref.values["task"] == c.values["task"]
    slip = s.cell("model=sgxcs_terminal,task=buttons5_slip,teacher=paper").config
    assert slip["env"] == {"n_buttons": 5, "slip": 0.1}
    noisy = s.cell("model=sgxcs_terminal,task=maze5,teacher=noisy").config["teacher"]
    assert noisy == {"kind": "oracle", "eps_mistake": 0.1, "eps_skip": 0.3}
    # the teachers where the must-show needs them, nothing twice
    teachers = {k for k in keys if "teacher=paper" not in k}
    assert len(teachers) == 33 and all("task=buttons" in k or "task=maze5" in k for k in teachers)
    alone = [k for k in teachers if "teacher=myopic" in k]  # the literature's, one by one
    assert len(alone) == 3 and all(k.startswith("model=sgxcs_terminal,") for k in alone)
    assert not any(k.startswith("model=sgxcs,") and "maze" in k for k in keys)


def test_teaching_fields_of_a_summary():
    teaching = {
        "to_optimal": {"0.5": {"problem": 99, "signals": 30}, "0.75": None, "1.0": None},
        "meaning": {"first_right": 99, "right_from": 1099, "stays": False},
        "switch": {"policy_optimal_from": 2399},
    }
    assert teaching_fields(teaching) == {
        "signals_to_50": 30,
        "signals_to_75": None,
        "signals_to_100": None,
        "meaning_right_from": 1099,
        "optimal_again_from": 2399,
    }
    assert teaching_fields(None) == {}


def test_a_cells_measure_is_the_optimum_where_its_runs_have_it():
    s = tasks_spec()
    runs = []
    for c in s.cells:
        maze = "maze" in c.key
        for seed, v in enumerate((100, None)):
            runs.append({"cell": c.key, "seed": seed, "status": "ok",
                         "measure": MEASURES[maze], "problems_to_convergence": None if maze else v,
                         "explore_problems_to_optimum": v if maze else None,
                         "signals_to_convergence": None, "signals_total": 5, "final_steps": 2.0,
                         "final_reward": 1.0, "final_macro": 3, "wall_s": 1.0})  # fmt: skip
    rows = {r["cell"]: r for r in cell_rows(s.cells, runs, s.cells[0].key)}
    maze = rows["model=xcs,task=maze5"]
    assert maze["measure"] == "explore_problems_to_optimum" and maze["converged"] == 1
    assert rows["model=xcs,task=buttons5"]["measure"] == "problems_to_convergence"


def test_a_small_study_over_two_tasks_end_to_end(tmp_path):
    spec = tmp_path / "two.toml"
    spec.write_text(
        '[sweep]\nmodels = ["{task}_xcs", "{task}_sgxcs_terminal"]\nseeds = 1\n'
        'reference = { model = "{task}_xcs" }\n[axes]\n'
        'task = [{ name = "buttons5", configs = "buttons" }, { name = "woods2" }]\n'
    )
    out = tmp_path / "out"
    argv = ["sweep", str(spec), "--out", str(out), "--jobs", "1", "--quiet",
            "--set", "run.problems=300", "--set", "run.teaching_every=50"]  # fmt: skip
    assert main(argv) == 0
    with open(out / "cells.csv", newline="") as f:
        cells = {r["cell"]: r for r in csv.DictReader(f)}
    assert cells["model=xcs,task=woods2"]["measure"] == "explore_problems_to_optimum"
    assert cells["model=sgxcs_terminal,task=buttons5"]["measure"] == "problems_to_convergence"
    assert cells["model=sgxcs_terminal,task=woods2"]["reference_cell"] == "model=xcs,task=woods2"
    with open(out / "table.csv", newline="") as f:
        runs = {r["cell"]: r for r in csv.DictReader(f)}
    guided = runs["model=sgxcs_terminal,task=woods2"]
    assert guided["measure"] == "explore_problems_to_optimum"
    summary = json.loads((out / "runs" / guided["cell"] / "seed0" / "summary.json").read_text())
    assert guided["meaning_right_from"] == str(summary["teaching"]["meaning"]["right_from"] or "")
    assert guided["explore_problems_to_optimum"] == str(
        summary["headline"]["explore_problems_to_optimum"] or ""
    )
    assert runs["model=xcs,task=woods2"]["signals_to_100"] == ""  # no teacher, no figure
    report = (out / "report.md").read_text()
    assert "explore problems to the optimum" in report and "| — | — |" in report
    assert (out / "fig_tasks.png").stat().st_size > 0 and "fig_tasks.png" in report


def test_the_bundled_field_comparison_spec():
    s = load_spec("field_comparison")
    assert len(s.cells) == 148 and s.seeds == list(range(10))
    maze = s.cell("model=xcs_advise,task=maze5,teacher=paper").config
    assert maze["run"]["env"] == "sgxcs/Maze5-v0" and maze["teacher"]["kind"] == "oracle"
    assert maze["feedback"]["method"] == "advise"
    slip = {c.values["teacher"] for c in s.cells if c.values["task"] == "buttons5_slip"}
    assert slip == {"paper"}  # the slip task: the paper's teacher only
    inverted = s.cell("model=xcs_advise,task=maze5,teacher=inverted").config["teacher"]
    assert inverted["kind"] == "oracle" and inverted["inverted"] is True
    pairs = contrast_pairs(s.contrasts, s.cells)  # the price of not knowing, per task, teacher
    assert len(pairs) == 100 and all(
        a.values["task"] == b.values["task"] and a.values["teacher"] == b.values["teacher"]
        for _, a, b in pairs
    )
    told = s.cell("model=xcs_advise,task=buttons7,teacher=inverted").config
    assert told["feedback"]["method"] == "advise" and told["teacher"]["inverted"] is True
    assert told["env"]["n_buttons"] == 7
    for c in s.cells:  # every method against XCS of its task, the paper's teacher
        ref = s.cell(s.reference[c.key]).values
        assert ref == {"model": "{task}_xcs", "task": c.values["task"], "teacher": "paper"}


def test_the_bundled_maze_remedies_spec():
    s = load_spec("maze_remedies")
    assert len(s.cells) == 6 and s.seeds == list(range(10))
    gradient = s.cell("model=maze6,remedy=gradient").config["task"]
    assert gradient["prediction_update"] == "gradient" and "specify" not in gradient
    assert s.cell("model=maze5,remedy=specify").config["task"]["specify"] is True
    assert s.reference["model=maze6,remedy=specify"] == "model=maze6,remedy=default"
