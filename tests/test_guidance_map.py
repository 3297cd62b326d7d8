"""The guidance map's per-size settings: which models get the size's XCS N, and the map's rows."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def gmap():
    spec = importlib.util.spec_from_file_location("guidance_map", ROOT / "benchmarks" /
                                                  "guidance_map.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    sys.modules["guidance_map"] = module
    spec.loader.exec_module(module)
    return module


def test_size_settings_reach_only_xcs_task_models(gmap):
    specs = ["xcs", "sgxcs:agent.bootstrap_actions=terminal", "buttons_qtable",
             "buttons_qtable_sgxcs_terminal"]  # fmt: skip
    assert gmap.sized_specs(specs, 5) == [(s, s) for s in specs]
    assert [sized for _, sized in gmap.sized_specs(specs, 10)] == [
        "xcs:task.N=4000",
        "sgxcs:agent.bootstrap_actions=terminal,task.N=4000",
        "buttons_qtable",  # a Q-table has no N
        "buttons_qtable_sgxcs_terminal",  # its social XCS keeps Table 1's
    ]
    assert gmap.problems_at(10) == 40000 and gmap.problems_at(7) == 20000
    assert gmap.problems_at(10, 300) == 300


def test_map_rows_name_models_by_their_listed_spec(gmap, tmp_path):
    from experiments.paper.reproduce import reproduce

    models = ["xcs", "buttons_qtable"]
    for n in (5, 10):
        specs = [sized for _, sized in gmap.sized_specs(models, n)]
        reproduce(tmp_path / f"n{n}", specs, 2, 120, 500, 500, 1, [f"env.n_buttons={n}"],
                  progress=False)  # fmt: skip
    rows = gmap.collect(tmp_path, [5, 10], models, 2, 120)
    assert [(r["key"], r["n_buttons"]) for r in rows] == [
        ("buttons_xcs", 5),
        ("buttons_qtable", 5),
        ("buttons_xcs", 10),
        ("buttons_qtable", 10),
    ]
    assert rows[2]["run_key"] == "buttons_xcs+task.N=4000"
    summary = tmp_path / "n10" / "runs" / "buttons_xcs+task.N=4000" / "seed0" / "summary.json"
    assert json.loads(summary.read_text())["config"]["task"]["N"] == 4000
    table = gmap.table(rows)
    assert "| XCS | 10 | 0/2 |" in table and "120 at 10 buttons" in table
