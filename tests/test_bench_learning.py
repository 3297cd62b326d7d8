"""`sgxcs bench --learning` (experiments.learning): the figures, the protocol of each exploit
learning mode (the raw loops do what `sgxcs run` does), resuming from the JSON file, the output
files and bad options. Few problems and one seed: no learning figure is asserted here."""

from __future__ import annotations

import json

import pytest

from experiments import bench
from experiments.bench import learning
from experiments.cli import main
from experiments.run.execute import execute
from experiments.run.trials import read_trials


def test_streak_counts_explore_problems_until_window_exploit_correct_in_a_row():
    assert learning.streak([1, 1, 0, 1, 1, 1], window=3) == 6
    assert learning.streak([1, 1, 1], window=3) == 3
    assert learning.streak([1, 0, 1, 0], window=2) is None


def test_median_counts_never_as_largest():
    assert learning.median([3, None, 1]) == 3
    assert learning.median([None, None, 1]) is None
    assert learning.median([4, 2, 1, 3]) == 2.5
    assert learning.median([1, 2, None, None]) is None
    assert learning.median([1.5]) == 1.5


@pytest.mark.parametrize("name", ["mux6", "woods2"])
@pytest.mark.parametrize("mode", ["none", "update", "full"])
def test_sgxcs_raw_loop_is_sgxcs_run_under_each_exploit_learning_mode(tmp_path, name, mode):
    p = bench.problem_from_config(name)
    config = learning.config_for(p, mode, 80)
    assert config["run"]["exploit_learning"] == mode
    execute(config, 2, tmp_path, progress=False)
    trials = read_trials(tmp_path / "trials.csv")
    task = (bench.mux_task(config, 80, 2) if p.kind == "mux" else bench.maze_task(config, 80, 2))
    n_inputs = config_inputs(config)
    model = bench.sgxcs_model(config, n_inputs, 2 if p.kind == "mux" else 8, 2)
    loop = (bench.sgxcs_mux if p.kind == "mux" else bench.sgxcs_maze)(model, task, 80, mode)
    exploit = [t for t in trials if t["mode"] == "exploit"]
    if p.kind == "mux":
        assert [t["optimal"] for t in exploit] == loop.exploit_optimal
    else:
        assert [float(t["steps"]) for t in exploit] == loop.exploit_outcome
    assert (trials[-1]["macro"], trials[-1]["micro"]) == (loop.macro, loop.micro)


def config_inputs(config):
    return int(bench.make_env(config).observation_space.shape[0])


def test_raw_loops_refuse_an_unknown_mode():
    with pytest.raises(ValueError, match="exploit_learning=True"):
        bench.exploit_mode(True)
    with pytest.raises(ValueError, match="'some'"):
        bench.exploit_mode("some")


def _run(tmp_path, *extra):
    return main(["bench", "--learning", "--only", "mux6", "--only", "woods2", "--seeds", "1",
                 "--problems", "40", "--window", "10", "--json", str(tmp_path / "l.json"),
                 "--markdown", str(tmp_path / "l.md"), "--quiet", *extra])  # fmt: skip


def test_learning_command_runs_sgxcs_alone_without_xcsf(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "xcsf_version", lambda: None)
    monkeypatch.setattr(bench.timing, "xcsf_version", lambda: None)  # machine() reads it
    assert _run(tmp_path) == 0
    text = capsys.readouterr().out
    assert "sgxcs median" in text and "xcsf median" not in text and "xcsf not installed" in text
    report = json.loads((tmp_path / "l.json").read_text())
    rows = report["rows"]
    # each config's own protocol (none for the multiplexer, update for the maze), then none
    assert [(r["problem"], r["exploit_learning"], r["system"], r["seed"]) for r in rows] == [
        ("mux6", "none", "sgxcs", 1),
        ("woods2", "update", "sgxcs", 1),
        ("woods2", "none", "sgxcs", 1),
    ]
    mux, maze, _ = rows
    assert 0.0 <= mux["accuracy_last"] <= 1.0 and 0 < mux["macro_over_N"] <= 1.0
    assert mux["explore_to_all_correct"] is None or 10 <= mux["explore_to_all_correct"] <= 40
    assert maze["mean_steps_last"] >= 1.0 and 0.0 <= maze["optimal_fraction_last"] <= 1.0
    figures = [(e["problem"], e["figure"]) for e in report["summary"]]
    assert figures == [("mux6", k) for k, _ in learning.FIGURES["mux"]] + 2 * [
        ("woods2", k) for k, _ in learning.FIGURES["maze"]
    ]
    assert report["summary"][1]["sgxcs"] == {"median": mux["accuracy_last"], "seeds": [1],
                                             "values": [mux["accuracy_last"]]}  # fmt: skip
    md = (tmp_path / "l.md").read_text().splitlines()
    assert md[0].startswith("sgxcs ") and md[2].startswith("| problem |")
    assert len(md) == 4 + len(report["summary"]) and md[4].startswith("| mux6 ")


def test_learning_command_reuses_stored_rows_unless_fresh(tmp_path, monkeypatch):
    monkeypatch.setattr(bench, "xcsf_version", lambda: None)
    monkeypatch.setattr(bench.timing, "xcsf_version", lambda: None)  # machine() reads it
    assert _run(tmp_path) == 0
    first = (tmp_path / "l.json").read_text()

    def fail(*args):
        raise AssertionError("a stored row was run again")

    monkeypatch.setattr(bench, "sgxcs_mux", fail)
    monkeypatch.setattr(bench, "sgxcs_maze", fail)
    assert _run(tmp_path) == 0
    assert json.loads((tmp_path / "l.json").read_text())["rows"] == json.loads(first)["rows"]
    with pytest.raises(AssertionError, match="run again"):
        _run(tmp_path, "--fresh")


def test_learning_beside_xcsf_on_the_same_problems(tmp_path, capsys):
    pytest.importorskip("xcsf", reason="xcsf is not in the dev extra: pip install 'sgxcs[bench]'")
    code = main(["bench", "--learning", "--only", "mux6", "--seeds", "1", "--problems", "40",
                 "--window", "10", "--exploit-learning", "none", "update", "full",
                 "--json", str(tmp_path / "l.json"), "--quiet"])  # fmt: skip
    assert code == 0
    assert "xcsf median" in capsys.readouterr().out
    rows = json.loads((tmp_path / "l.json").read_text())["rows"]
    assert [(r["exploit_learning"], r["system"]) for r in rows] == [
        (m, s) for m in ("none", "update", "full") for s in ("sgxcs", "xcsf")
    ]
    assert all(0 < r["micro"] <= 400 for r in rows)


def test_xcsf_full_exploit_learning_restores_its_exploration():
    pytest.importorskip("xcsf", reason="xcsf is not in the dev extra: pip install 'sgxcs[bench]'")
    p = bench.problem_from_config("mux6")
    config = learning.config_for(p, "full", 40)
    task = bench.mux_task(config, 40, 0)
    c = bench.sgxcs_model(config, 6, 2, 0).config
    x = bench.xcsf_model(bench.xcsf_params(c, 0, True), 6, 2)
    bench.xcsf_mux(x, task, 40, "full")
    assert x.get_params()["p_explore"] == 1.0


@pytest.mark.parametrize(
    "args, named",
    [
        (["--exploit-learning", "bogus"], "bogus"),
        (["--only", "maze99"], "maze99"),
        (["--window", "0"], "--window"),
        (["--problems", "0"], "--problems"),
        (["--repeat", "2"], "--repeat"),
        (["--seed", "3"], "--seeds"),
    ],
)
def test_learning_command_refuses_bad_options(capsys, args, named):
    assert main(["bench", "--learning", "--quiet", *args]) == 2
    assert named in capsys.readouterr().err
