"""Sweep specs (experiments.study.spec): the grid of cells, exclusions, the reference cell, the
bundled study spec, and the refusal of bad specs by name; per-cell statistics helpers."""

from __future__ import annotations

import math

import pytest

from experiments.analysis import stats
from experiments.cli import main
from experiments.run import config as cfg
from experiments.study.spec import load_spec, parse_spec

BASE = {"sweep": {"base": "buttons_sgxcs_qvalue", "seeds": 3}}


def spec(**tables):
    data = {k: dict(v) for k, v in BASE.items()}
    for k, v in tables.items():
        if k == "sweep":
            data["sweep"].update(v)
        else:
            data[k] = v
    return parse_spec(data, "test.toml")


def test_the_grid_is_the_product_of_the_axes_minus_exclusions():
    s = spec(
        axes={"teacher": {"engagement": [1, 0.1], "consistency": [1, 0.9, 0.8]}},
        exclude=[{"teacher": {"engagement": 0.1, "consistency": [0.9, 0.8]}}],
    )
    assert [c.values for c in s.cells] == [
        {"teacher.engagement": 1, "teacher.consistency": 1},
        {"teacher.engagement": 1, "teacher.consistency": 0.9},
        {"teacher.engagement": 1, "teacher.consistency": 0.8},
        {"teacher.engagement": 0.1, "teacher.consistency": 1},
    ]
    assert s.cells[1].key == "teacher.engagement=1,teacher.consistency=0.9"
    assert s.cells[1].label == "engagement=1, consistency=0.9"
    assert s.seeds == [0, 1, 2] and s.reference == s.cells[0].key
    base = cfg.load("buttons_sgxcs_qvalue")
    for c in s.cells:
        assert c.config["teacher"] == {
            **base["teacher"],
            "engagement": c.values["teacher.engagement"],
            "consistency": c.values["teacher.consistency"],
        }
        assert c.config["run"]["name"] == c.key
        assert {k: v for k, v in c.config.items() if k not in ("run", "teacher")} == {
            k: v for k, v in base.items() if k not in ("run", "teacher")
        }


def test_fixed_values_overrides_models_and_reference():
    s = spec(
        sweep={
            "base": None,
            "models": ["buttons_sgxcs_qvalue", "buttons_rbxcs"],
            "reference": {"model": "buttons_rbxcs", "task": {"N": 500}},
        },
        fixed={"run": {"problems": 300}},
        axes={"task.N": [500, 800]},
    )
    assert [c.key for c in s.cells] == [
        "model=buttons_sgxcs_qvalue,task.N=500",
        "model=buttons_sgxcs_qvalue,task.N=800",
        "model=buttons_rbxcs,task.N=500",
        "model=buttons_rbxcs,task.N=800",
    ]
    assert s.reference == "model=buttons_rbxcs,task.N=500"
    assert s.cells[2].config["teacher"]["kind"] == "task_state"
    assert all(c.config["run"]["problems"] == 300 for c in s.cells)
    assert s.cells[0].label == "buttons_sgxcs_qvalue, N=500"
    over = parse_spec(
        {"sweep": {"base": "buttons_xcs"}, "axes": {"task": {"N": [400, 600]}}},
        "t.toml",
        seeds=2,
        overrides=["run.problems=50"],
    )
    assert over.seeds == [0, 1] and over.cells[0].config["run"]["problems"] == 50


def test_the_bundled_study_spec():
    s = load_spec("engagement_consistency")
    assert s.base == "buttons_sgxcs_terminal"
    assert s.axes == {
        "teacher.engagement": [1, 0.3, 0.1, 0.03],
        "teacher.consistency": [1, 0.9, 0.8],
    }
    assert len(s.cells) == 12 and s.seeds == list(range(10))
    assert s.reference == "teacher.engagement=1,teacher.consistency=1"
    assert all(c.config["agent"]["bootstrap_actions"] == "terminal" for c in s.cells)
    assert load_spec("engagement_consistency", seeds=2).seeds == [0, 1]


@pytest.mark.parametrize(
    "tables, named",
    [
        ({"axes": {"teacher": {"engagement": 0.3}}}, "non-empty list"),
        ({"axes": {"nope": {"x": [1]}}}, "unknown section 'nope'"),
        ({"axes": {"teacher.engagement": [1, 1]}}, "lists a value twice"),
        ({"axes": {"teacher.engagement": [1]}, "exclude": [{"teacher.x": 1}]}, "not an axis"),
        (
            {"axes": {"teacher.engagement": [1]}, "exclude": [{"teacher.engagement": 5}]},
            "not a value of the axis",
        ),
        (
            {"axes": {"teacher.engagement": [1]}, "exclude": [{"teacher.engagement": 1}]},
            "leave no cell",
        ),
        (
            {
                "axes": {"teacher.engagement": [1, 0.5]},
                "sweep": {"reference": {"teacher.engagement": 0.7}},
            },
            "matches 0 cells",
        ),
        ({"sweep": {"models": ["buttons_xcs"]}}, "not both"),
        ({"sweep": {"seeds": 0}}, "sweep.seeds"),
        ({"sweep": {"colour": 1}}, "unknown key"),
        ({"fixed": {"teacher.engagement": 1}, "axes": {"teacher.engagement": [1]}}, "also an axis"),
        (
            {"sweep": {"base": "buttons_xcs"}, "axes": {"teacher.engagement": [1]}},
            "has no [teacher] section",
        ),
        ({"sweep": {"base": "nope"}}, "not found"),
        ({"axes": {"run.problems": ["many"]}}, "run.problems='many'"),
    ],
)
def test_bad_specs_are_refused_by_name(tables, named):
    with pytest.raises((ValueError, FileNotFoundError)) as e:
        spec(**tables)
    assert named in str(e.value)


def test_an_override_may_not_change_an_axis():
    with pytest.raises(ValueError, match="is an axis"):
        parse_spec(
            {"sweep": {"base": "buttons_xcs"}, "axes": {"task.N": [400]}},
            "t.toml",
            overrides=["task.N=500"],
        )


def test_the_command_refuses_a_bad_spec_and_bad_options(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nbase = "buttons_sgxcs_qvalue"\n[axes]\nteacher.engagement = [2.0]\n')
    out = str(tmp_path / "out")
    assert main(["sweep", str(bad), "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "engagement=2.0" in err and "probability" in err  # found before any run
    assert main(["sweep", "nope", "--out", out]) == 2
    assert main(["sweep", "engagement_consistency", "--address", "x:1", "--out", out]) == 2
    assert "--address" in capsys.readouterr().err
    assert main(["sweep", "engagement_consistency", "--seeds", "0", "--out", out]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_quantiles_rank_runs_that_never_converged_last():
    assert stats.quantile([10, 20, 30, 40, 50], 0.25) == 20
    assert stats.quantile([10, 20, 30, 40], 0.25) == 17.5
    assert stats.quantile([10, 20, None, None], 0.25) == 17.5
    assert stats.quantile([10, 20, None, None], 0.75) is None  # between 20 and "never"
    assert stats.quantile([10, None], 0.0) == 10
    assert stats.quantile([], 0.5) is None


def test_holm_correction():
    adjusted = stats.holm([0.01, None, 0.04, 0.03])
    assert adjusted[1] is None
    # sorted 0.01, 0.03, 0.04 -> 3 * 0.01, max(0.03, 2 * 0.03), max(0.06, 1 * 0.04)
    assert [adjusted[i] for i in (0, 3, 2)] == pytest.approx([0.03, 0.06, 0.06])
    assert stats.holm([0.9, 0.8]) == [1.0, 1.0]
    assert all(p is None or 0 <= p <= 1 and not math.isnan(p) for p in adjusted)


def test_a_reference_of_some_axes_gives_each_cell_its_own(tmp_path):
    from experiments.analysis import tables as table
    from experiments.study.spec import load_spec

    path = tmp_path / "map.toml"
    path.write_text(
        '[sweep]\nmodels = ["buttons_xcs", "buttons_qtable"]\nseeds = 2\n'
        'reference = { model = "buttons_xcs" }\n'
        "[fixed]\nrun.problems = 50\n[axes]\nenv.n_buttons = [3, 4]\n"
    )
    spec = load_spec(path)
    refs = spec.reference
    assert isinstance(refs, dict) and len(refs) == 4
    for cell in spec.cells:
        ref = next(c for c in spec.cells if c.key == refs[cell.key])
        assert ref.values["model"] == "buttons_xcs"
        assert ref.values["env.n_buttons"] == cell.values["env.n_buttons"]
    runs = [{"cell": c.key, "status": "ok", "problems_to_convergence": 10 + i, "converged": True,
             "signals_to_convergence": 0, "signals_total": 0, "final_steps": 1, "final_reward": 1,
             "final_macro": 1, "wall_s": 1.0} for i, c in enumerate(spec.cells) for _ in range(2)]
    rows = {r["cell"]: r for r in table.cell_rows(spec.cells, runs, refs)}
    assert sum(r["reference"] for r in rows.values()) == 2
    assert all(r["reference_cell"] == refs[k] for k, r in rows.items())
