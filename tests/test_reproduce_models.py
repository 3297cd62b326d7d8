"""Which models a reproduction runs: bundled names, aliases, paths, overrides; its layout."""

from __future__ import annotations

import json
import tomllib

import pytest

from experiments.paper import figures, results
from experiments.run import config as cfg


def test_aliases_and_defaults_give_the_papers_three_models():
    models = results.resolve_models(["xcs", "sgxcs", "buttons_rbxcs"], 1000, 50)
    assert [m.key for m in models] == list(results.PAPER_MODELS)
    assert [m.label for m in models] == ["XCS", "SGXCS", "RBXCS"]
    for m in models:
        assert m.config["run"]["problems"] == 1000
        assert m.config["run"]["window"] == 50
        base = cfg.load(m.key)
        assert {k: v for k, v in m.config.items() if k != "run"} == {
            k: v for k, v in base.items() if k != "run"
        }


def test_common_overrides_touch_only_models_with_that_section():
    xcs, sgxcs = results.resolve_models(
        ["xcs", "sgxcs"], 100, 10, ["agent.bootstrap_experience=false", "task.N=500"]
    )
    assert "agent" not in xcs.config  # XCS has no social machinery
    assert sgxcs.config["agent"]["bootstrap_experience"] is False
    assert xcs.config["task"]["N"] == 500 and sgxcs.config["task"]["N"] == 500
    assert (xcs.key, sgxcs.key) == ("buttons_xcs", "buttons_sgxcs")


def test_per_model_overrides_make_a_model_of_their_own():
    models = results.resolve_models(
        ["sgxcs", "sgxcs:agent.bootstrap_experience=false,task.N=800"], 100, 10
    )
    a, b = models
    assert a.key == "buttons_sgxcs"
    assert b.key == "buttons_sgxcs+agent.bootstrap_experience=false,task.N=800"
    assert b.label == "SGXCS (agent.bootstrap_experience=false, task.N=800)"
    assert b.config["agent"]["bootstrap_experience"] is False and b.config["task"]["N"] == 800
    assert b.config["run"]["name"] == b.key
    named = results.resolve_models(["sgxcs:run.name=abl,agent.bootstrap_ga=true"], 100, 10)
    assert named[0].key == "abl"


def test_a_path_to_a_toml_config(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text((cfg.CONFIG_DIR / "buttons_xcs.toml").read_text())
    (m,) = results.resolve_models([str(path)], 100, 10)
    assert m.key == "mine" and m.label == "mine" and m.spec == str(path)


def test_bad_model_lists_are_refused():
    with pytest.raises(ValueError, match="listed twice"):
        results.resolve_models(["xcs", "buttons_xcs"], 100, 10)
    with pytest.raises(FileNotFoundError):
        results.resolve_models(["no_such_model"], 100, 10)
    with pytest.raises(ValueError):
        results.resolve_models(["sgxcs:nosuchsection.x=1"], 100, 10)
    with pytest.raises(ValueError):
        results.resolve_models([], 100, 10)


def test_split_spec():
    assert results.split_spec("xcs") == ("xcs", [])
    assert results.split_spec("a.toml:task.N=5,env.x=[1,2],agent.y=true") == (
        "a.toml",
        ["task.N=5", "env.x=[1,2]", "agent.y=true"],
    )


def test_manifest_and_saved_configs_round_trip(tmp_path):
    models = results.resolve_models(["xcs", "sgxcs"], 100, 10, ["task.N=500"])
    manifest = results.make_manifest(models, 3, 100, 10, 20, ["task.N=500"])
    results.write_manifest(tmp_path, manifest)
    assert results.read_manifest(tmp_path) == json.loads(json.dumps(manifest))
    assert results.models_of(manifest) == models
    assert manifest["seeds"] == [0, 1, 2]
    for m in models:
        saved = tomllib.loads((tmp_path / "configs" / f"{m.key}.toml").read_text())
        assert saved == m.config
        assert cfg.load(tmp_path / "configs" / f"{m.key}.toml") == m.config
    assert results.run_dir(tmp_path, "buttons_xcs", 2) == tmp_path / "runs/buttons_xcs/seed2"


def test_read_manifest_refuses_other_folders(tmp_path):
    with pytest.raises(FileNotFoundError):
        results.read_manifest(tmp_path)
    (tmp_path / results.MANIFEST).write_text('{"format": "other"}')
    with pytest.raises(ValueError):
        results.read_manifest(tmp_path)


def test_figure_panels():
    paper = results.resolve_models(["xcs", "sgxcs", "rbxcs"], 100, 10)
    titles = [t for t, _ in figures.panels(paper)]
    assert titles == ["(a) XCS vs. SGXCS", "(b) XCS vs. RBXCS"]  # as the paper's Figures 3-5
    other = results.resolve_models(["xcs", "rbxcs", "sgxcs"], 100, 10)
    layout = figures.panels(other)
    assert [t for t, _ in layout] == ["(a) XCS vs. RBXCS", "(b) XCS vs. SGXCS", "(c) all models"]
    assert layout[-1][1] == other
    assert [t for t, _ in figures.panels(paper[:1])] == ["XCS"]
