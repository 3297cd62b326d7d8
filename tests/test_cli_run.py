"""`sgxcs run` through ``experiments.cli.main``: the files it writes, determinism, and the
refusal of bad ``--set`` overrides (exit code 2, naming what is wrong)."""

from __future__ import annotations

import csv
import json

import pytest

from experiments.cli import main

COLUMNS = ["problem", "mode", "steps", "reward", "optimal", "macro", "micro", "signals"]
SHORT = ["--set", "run.problems=400", "--quiet"]


def run(tmp_path, name: str, seed: int = 0, extra: list[str] | None = None) -> int:
    return main(["run", "mux6", "--seed", str(seed), "--out", str(tmp_path / name)]
                + SHORT + (extra or []))  # fmt: skip


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Three short mux6 runs: seed 0 twice (two folders) and seed 1."""
    tmp = tmp_path_factory.mktemp("cli_run")
    codes = {name: run(tmp, name, seed) for name, seed in (("a", 0), ("b", 0), ("c", 1))}
    return tmp, codes


def test_run_writes_trials_with_the_columns_and_alternating_modes(runs):
    tmp, codes = runs
    assert codes == {"a": 0, "b": 0, "c": 0}
    with open(tmp / "a" / "trials.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == COLUMNS
    body = rows[1:]
    assert len(body) == 400
    assert [int(r[0]) for r in body] == list(range(400))
    assert [r[1] for r in body] == ["explore", "exploit"] * 200
    for r in body:
        assert int(r[2]) == 1  # the multiplexer is single-step
        assert float(r[3]) in (0.0, 1000.0)
        assert int(r[4]) in (0, 1)
        assert 1 <= int(r[5]) <= int(r[6]) <= 400  # macro <= micro <= N
        assert int(r[7]) == 0  # no teacher
    assert not (tmp / "a" / "trials.csv.partial").exists()


def test_run_writes_summary(runs):
    tmp, _ = runs
    summary = json.loads((tmp / "a" / "summary.json").read_text())
    for key in ("config", "seed", "version", "wall_s", "problems_per_s", "headline"):
        assert key in summary, key
    assert summary["seed"] == 0
    assert summary["config"]["run"]["problems"] == 400
    assert summary["config"]["run"]["env"] == "sgxcs/Mux6-v0"
    assert summary["config"]["task"]["N"] == 400
    assert summary["wall_s"] > 0 and summary["problems_per_s"] > 0
    headline = summary["headline"]
    assert "exploit_accuracy_last_1000" in headline
    assert "explore_problems_to_1000_correct" in headline
    assert 0.0 <= headline["exploit_accuracy_last_1000"] <= 1.0


def test_same_config_and_seed_give_identical_trials(runs):
    tmp, _ = runs
    a = (tmp / "a" / "trials.csv").read_bytes()
    assert a == (tmp / "b" / "trials.csv").read_bytes()


def test_another_seed_gives_another_file(runs):
    tmp, _ = runs
    assert (tmp / "a" / "trials.csv").read_bytes() != (tmp / "c" / "trials.csv").read_bytes()


@pytest.mark.parametrize(
    "override, named",
    [
        ("bogus.x=1", "bogus"),  # unknown section
        ("run.foo=1", "run.foo"),  # unknown run key
        ("run.problems=abc", "run.problems"),  # bad type
        ("run.problems=0", "run.problems"),  # bad value
        ("run.headline=fast", "run.headline"),
        ("task.N=-5", "N"),  # an XCS parameter out of range
        ("task.p_hash=2.0", "p_hash"),
        ("task.foo=1", "foo"),  # an unknown XCS parameter
        ("runproblems=5", "runproblems"),  # not section.key=value
    ],
)
def test_bad_set_is_refused_with_exit_2_naming_it(tmp_path, capsys, override, named):
    code = main(["run", "mux6", "--out", str(tmp_path / "out"), "--quiet", "--set", override])
    err = capsys.readouterr().err
    assert code == 2
    assert named in err
    assert not (tmp_path / "out" / "trials.csv").exists()


def test_unknown_xcs_parameter_is_refused_by_name(tmp_path, capsys):
    code = main(["run", "mux6", "--out", str(tmp_path / "o"), "--quiet", "--set", "task.foo=1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown XCS parameter" in err and "'foo'" in err


def test_unknown_config_is_refused(tmp_path, capsys):
    code = main(["run", "no_such_config", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "no_such_config" in capsys.readouterr().err


def test_a_folder_named_like_a_bundled_config_or_spec_does_not_shadow_it(tmp_path, monkeypatch):
    from experiments.run import config as cfg
    from experiments.study.spec import resolve_spec_path

    monkeypatch.chdir(tmp_path)
    (tmp_path / "mux6").mkdir()
    (tmp_path / "engagement_consistency").mkdir()
    assert cfg.resolve_path("mux6") == cfg.CONFIG_DIR / "mux6.toml"
    assert resolve_spec_path("engagement_consistency").name == "engagement_consistency.toml"
    with pytest.raises(FileNotFoundError, match=r"sweep spec 'nope' not found; bundled sweep"):
        resolve_spec_path("nope")
    # a folder given by a name nothing is bundled under is read, and refused by name
    (tmp_path / "folder").mkdir()
    with pytest.raises(ValueError, match="config folder: not a readable TOML file"):
        cfg.load("folder")
    from experiments.study.spec import load_spec

    with pytest.raises(ValueError, match="sweep spec folder: not a readable TOML file"):
        load_spec("folder")


def test_run_ends_with_lines_for_a_person_and_its_folder_or_json_for_a_script(tmp_path, capsys):
    assert run(tmp_path, "h") == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("mux6 seed 0: 400 problems in ")
    assert lines[1].startswith("  headline: ") and "exploit accuracy last 1000" in lines[1]
    assert lines[-1] == f"  results: {tmp_path / 'h'} (trials.csv, summary.json)"
    assert run(tmp_path, "h", extra=["--json"]) == 0  # the completed run, as JSON
    printed = json.loads(capsys.readouterr().out)
    assert printed["out"] == str(tmp_path / "h") and "exploit_accuracy_last_1000" in printed
