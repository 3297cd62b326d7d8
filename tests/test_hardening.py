"""Issue 9: no hang, no silent loss, a clear refusal for every bad input.

One test (or one parametrized group) per row of the issue's table: two writers of one run folder,
N below the number of actions, a damaged run folder, tracebacks turned into refusals, values
that were silently accepted, and unclear messages. (Row 4, ``XCS.learn`` on a state never
matched, belongs to the XCS core.) Every CLI refusal is exit code 2 with one line on stderr that
names the bad value.
"""

from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from experiments import bench
from experiments.cli import main
from experiments.paper import reproduce, results
from experiments.run import folder as runfolder
from experiments.run.execute import completed
from experiments.run.trials import read_trials
from sgxcs.checks import REWARD_LIMIT, bounded_reward
from sgxcs.config import XCSConfig
from sgxcs.qtable import QTable, QTableParams
from sgxcs.xcs import XCS

REPO = Path(__file__).resolve().parents[1]
FINAL = ("trials.csv", "summary.json", "task_model.json", "social_model.json", "contingency.json")


def refused(capsys, argv: list[str], *named: str) -> str:
    """Run the CLI, expect exit 2 and one line on stderr naming every one of ``named``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sgxcs: error: "), err
    assert "Traceback" not in err
    for text in named:
        assert text in err, (text, err)
    return err


def run_args(out: Path, *extra: str, config: str = "mux6", problems: int = 200) -> list[str]:
    return ["run", config, "--out", str(out), "--quiet", "--set", f"run.problems={problems}",
            *extra]  # fmt: skip


def no_final_files(folder: Path) -> None:
    assert not any((folder / n).exists() for n in FINAL), sorted(os.listdir(folder))


# -- row 1: two writers of one run folder -------------------------------------------------------


def test_row1_a_second_run_into_a_folder_being_written_is_refused(tmp_path, capsys):
    out = tmp_path / "c"
    first = subprocess.Popen(
        [sys.executable, "-m", "experiments", *run_args(out, problems=10_000_000)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 600  # a loaded machine starts slowly
        while not (out / runfolder.PARTIAL).exists() and time.monotonic() < deadline:
            assert first.poll() is None, first.stderr.read()
            time.sleep(0.02)
        refused(capsys, run_args(out, "--seed", "1"), str(out), "another sgxcs command")
        assert first.poll() is None  # the first run goes on, alone
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=300)
    assert first.returncode == 130
    no_final_files(out)


def test_row1_a_folder_holding_another_run_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(run_args(out)) == 0
    before = {n: (out / n).read_bytes() for n in ("trials.csv", "summary.json")}
    capsys.readouterr()
    refused(capsys, run_args(out, "--seed", "1"), "another config or seed", "summary.json")
    refused(capsys, run_args(out, "--set", "task.N=300"), "another config or seed")
    assert {n: (out / n).read_bytes() for n in before} == before
    assert main(run_args(out)) == 0  # the same config and seed: complete, skipped
    assert {n: (out / n).read_bytes() for n in before} == before
    config = json.loads(before["summary.json"])["config"]
    assert completed(out, config, 0) is not None
    assert completed(out, config, 1) is None
    assert completed(out, {**config, "run": {**config["run"], "problems": 201}}, 0) is None


def test_row1_the_summary_records_what_the_folder_holds(tmp_path):
    out = tmp_path / "c"
    assert main(run_args(out)) == 0
    summary = json.loads((out / "summary.json").read_text())
    files = summary["files"]
    assert set(files) == {"trials.csv", "task_model.json"}
    assert files["trials.csv"]["rows"] == summary["problems"] == 200
    for name, rec in files.items():
        assert rec == runfolder.file_record(out / name, rows=name == "trials.csv")
    assert summary["seed"] == 0 and summary["config"]["run"]["problems"] == 200


# -- row 2: N below the number of actions --------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "override", "expected"),
    [
        ("mux6", "task.N=1", "N >= 2"),
        ("buttons_xcs", "task.N=5", "N >= 6"),  # 5 buttons: 6 actions
        ("buttons_sgxcs", "social.N=3", "N >= 6"),
    ],
)
def test_row2_N_below_the_actions_is_refused_before_any_work(
    tmp_path, capsys, config, override, expected
):
    out = tmp_path / "o"
    refused(capsys, run_args(out, "--set", override, config=config), "N=", expected)
    assert not out.exists()  # refused before the folder was touched


def test_row2_xcs_refuses_N_below_theta_mna_and_runs_at_the_bound():
    with pytest.raises(ValueError, match=r"N=1 is invalid: expected N >= 2"):
        XCS(6, 2, XCSConfig(N=1))
    with pytest.raises(ValueError, match=r"N=5 is invalid: expected N >= 6"):
        XCS(9, 6, XCSConfig(N=5))
    rng = np.random.default_rng(0)
    for config, n_actions in ((XCSConfig(N=2), 2), (XCSConfig(N=1, theta_mna=1), 2)):
        x = XCS(6, n_actions, config, seed=0)
        for _ in range(300):
            s = rng.integers(0, 2, 6)
            a = x.act(s, True)
            x.learn(s, a, 1000.0 if a == 0 else 0.0)
        assert x.micro_size() <= config.N


# -- row 3: a damaged run folder -----------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncate", "empty", "edit"])
def test_row3_a_damaged_run_is_redone_not_trusted(tmp_path, capsys, damage):
    out = tmp_path / "c"
    assert main(run_args(out)) == 0
    good = (out / "trials.csv").read_bytes()
    lines = good.decode().splitlines(keepends=True)
    damaged = {
        "truncate": "".join(lines[:101]),
        "empty": "",
        "edit": "".join(lines[:50]) + lines[50].replace("exploit", "explore") + "".join(lines[51:]),
    }[damage]
    (out / "trials.csv").write_text(damaged)
    capsys.readouterr()
    assert main(run_args(out)) == 0
    err = capsys.readouterr().err
    assert f"{out / 'trials.csv'}" in err and "redoing the run" in err
    if damage == "truncate":
        assert "100 rows where 200 are recorded" in err
    assert (out / "trials.csv").read_bytes() == good  # redone, byte-identical


def test_row3_a_missing_model_file_is_not_a_complete_run(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(run_args(out)) == 0
    (out / "task_model.json").unlink()
    capsys.readouterr()
    assert main(run_args(out)) == 0
    assert "task_model.json: missing" in capsys.readouterr().err
    assert (out / "task_model.json").exists()


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory) -> Path:
    """A tiny reproduction: XCS on the button task, one run of 60 problems."""
    root = tmp_path_factory.mktemp("repro")
    reproduce.reproduce(root, ["xcs"], runs=1, problems=60, window=3, smooth=5, jobs=1,
                        progress=False)  # fmt: skip
    return root


def copy_of(reproduction: Path, tmp_path: Path) -> Path:
    root = tmp_path / "copy"
    subprocess.run(["cp", "-a", str(reproduction), str(root)], check=True)
    return root


def test_row3_figures_refuse_a_damaged_run_naming_the_file(reproduction, tmp_path, capsys):
    root = copy_of(reproduction, tmp_path)
    trials = results.run_dir(root, "buttons_xcs", 0) / "trials.csv"
    good = trials.read_bytes()
    trials.write_bytes(b"".join(good.splitlines(keepends=True)[:11]))
    refused(capsys, ["figures", str(root)], str(trials), "10 rows where 60 are recorded")
    trials.write_bytes(b"")
    refused(capsys, ["figures", str(root)], str(trials))
    # the same reproduce command redoes it, saying so, and the figures follow
    reproduce.reproduce(root, ["xcs"], runs=1, problems=60, window=3, smooth=5, jobs=1,
                        progress=False)  # fmt: skip
    assert f"{trials}: 0 rows where 60 are recorded" in capsys.readouterr().err
    assert trials.read_bytes() == good
    assert main(["figures", str(root)]) == 0


# -- row 5: tracebacks become refusals ----------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "override", "named"),
    [
        ("mux6", "run.env=sgxcs/Nope-v0", ["run.env", "Nope"]),
        ("mux6", "run.env=NoSuchEnv-v0", ["run.env", "NoSuchEnv"]),
        ("mux6", "env.foo=1", ["'foo'", "n_bits"]),
        ("mux6", "env.n_bits=7", ["n_bits"]),
        ("mux6", "env.max_episode_steps=abc", ["max_episode_steps", "'abc'"]),
        ("buttons_sgxcs", "teacher.loudness=3", ["'loudness'", "engagement"]),
        ("buttons_sgxcs", "teacher.engagement=abc", ["engagement", "'abc'"]),
        ("buttons_sgxcs", "agent.gamma=abc", ["gamma", "'abc'", "float"]),
        ("buttons_sgxcs", "agent.bootstrap_ga=3", ["bootstrap_ga", "bool"]),
        ("mux6", "teacher.kind=paper", ["teacher.kind", "[social]"]),
        ("mux6", 'run.name="../x"', ["run.name", "'../x'"]),
    ],
)
def test_row5_bad_values_are_refused_without_a_traceback(tmp_path, capsys, config, override, named):
    out = tmp_path / "o"
    refused(capsys, run_args(out, "--set", override, config=config), *named)
    assert not out.exists()


def test_row5_a_button_teacher_on_another_task_is_refused(tmp_path, capsys):
    argv = run_args(tmp_path / "o", "--set", "teacher.kind=paper", "--set", "social.model=xcs")
    refused(capsys, argv, "teacher.kind='paper'", "sgxcs/Mux6-v0")


def test_row5_an_out_that_is_a_file_or_unwritable_is_refused(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    refused(capsys, run_args(f), "--out", str(f), "is a file")
    refused(capsys, run_args(f / "sub"), "--out", str(f / "sub"), f"{f} is a file")
    if os.geteuid() == 0:  # root writes anywhere but on a read-only file system
        readonly = Path("/sys/sgxcs-test")
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        readonly = ro / "out"
    refused(capsys, run_args(readonly), "--out", str(readonly))
    assert f.read_text() == "x"


def test_row5_figures_on_a_file_or_a_bad_manifest_is_refused(reproduction, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    refused(capsys, ["figures", str(f)], str(f), "not a folder")
    refused(capsys, ["figures", str(tmp_path / "none")], "does not exist")
    root = copy_of(reproduction, tmp_path)
    manifest = json.loads((root / results.MANIFEST).read_text())
    for key, edit in (
        ("seeds", lambda m: m.pop("seeds")),
        ("window", lambda m: m.pop("window")),
        ("problems", lambda m: m.update(problems="many")),
        ("models", lambda m: m.update(models=[])),
        ("models[0].config", lambda m: m["models"][0].pop("config")),
        ("models[0].key", lambda m: m["models"][0].update(key="../x")),
    ):
        bad = copy.deepcopy(manifest)
        edit(bad)
        (root / results.MANIFEST).write_text(json.dumps(bad))
        refused(capsys, ["figures", str(root)], str(root / results.MANIFEST), key)
    (root / results.MANIFEST).write_text("[1, 2]")
    refused(capsys, ["figures", str(root)], "not a reproduction manifest")


def test_row5_bench_json_to_a_folder_is_refused_before_the_bench(tmp_path, capsys, monkeypatch):
    def no_bench(*args, **kwargs):
        raise AssertionError("the bench ran before --json was checked")

    monkeypatch.setattr(bench, "run_bench", no_bench)
    refused(capsys, ["bench", "--only", "mux6", "--json", str(tmp_path)], "--json", "folder")
    f = tmp_path / "afile"
    f.write_text("x")
    refused(capsys, ["bench", "--only", "mux6", "--json", str(f / "b.json")], "--json")
    refused(capsys, ["bench", "--only", "mux6", "--seed", "-1"], "--seed -1")


# -- row 6: no longer silently accepted ----------------------------------------------------------


def test_row6_figures_window_0_is_refused(reproduction, tmp_path, capsys):
    root = copy_of(reproduction, tmp_path)
    refused(capsys, ["figures", str(root), "--window", "0"], "--window 0")
    refused(capsys, ["figures", str(root), "--smooth", "0"], "--smooth 0")
    with pytest.raises(ValueError, match="--window 0"):
        reproduce.redraw(root, window=0)


@pytest.mark.parametrize("section", ["contingency.model=counts", "social.model=xcs"])
def test_row6_a_section_the_config_does_not_use_is_refused(tmp_path, capsys, section):
    name = section.split(".")[0]
    refused(capsys, run_args(tmp_path / "o", "--set", section), f"[{name}]", "unused")


@pytest.mark.parametrize("n_inputs", [1.7, 0, True, "6"])
def test_row6_xcs_sizes_must_be_integers(n_inputs):
    with pytest.raises(ValueError, match=f"n_inputs={n_inputs!r}"):
        XCS(n_inputs, 2)
    with pytest.raises(ValueError, match="n_actions=2.5"):
        XCS(6, 2.5)


@pytest.fixture(scope="module")
def saved_xcs() -> dict:
    x = XCS(6, 2, XCSConfig(N=50), seed=0)
    rng = np.random.default_rng(0)
    for _ in range(100):
        s = rng.integers(0, 2, 6)
        x.learn(s, x.act(s, True), 1000.0 * float(s[0]))
    data = x.to_dict()
    assert len(data["classifiers"]) >= 2
    return data


def _duplicate(d: dict) -> None:
    first = dict(d["classifiers"][0], numerosity=1)
    d["classifiers"][0]["numerosity"] = 1
    d["classifiers"].append(first)


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (lambda d: d["classifiers"][0].update(numerosity=2.7), "numerosity 2.7"),
        (lambda d: d["classifiers"][0].update(numerosity=True), "numerosity True"),
        (lambda d: d["classifiers"][0].update(experience=1.5), "experience 1.5"),
        (lambda d: d.update(time=-1), "time=-1"),
        (lambda d: d.update(time=2.5), "time=2.5"),
        (lambda d: d["classifiers"][0].update(action_set_size=-3.0), "action_set_size -3.0"),
        (lambda d: d["classifiers"][0].update(action_set_size=0.0), "action_set_size 0.0"),
        (lambda d: d["classifiers"][0].update(time_stamp=-1), "time_stamp -1"),
        (lambda d: d["classifiers"][0].update(time_stamp=10**9), "time_stamp=1000000000"),
        (lambda d: d["classifiers"][0].update(prediction=float("nan")), "prediction nan"),
        (lambda d: d["classifiers"][0].pop("fitness"), "missing field 'fitness'"),
        (_duplicate, "have the same condition"),
        (lambda d: d["config"].update(N=1), "N=1 is invalid"),
        (lambda d: d.update(n_inputs=6.5), "n_inputs"),
    ],
)
def test_row6_a_bad_model_file_is_refused_naming_the_field(tmp_path, saved_xcs, edit, named):
    data = copy.deepcopy(saved_xcs)
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    model = XCS(6, 2, XCSConfig(N=50), seed=1)
    before = model.to_dict()
    with pytest.raises(ValueError, match=str(path)) as e:
        model.load(path)
    assert named in str(e.value)
    assert model.to_dict() == before
    with pytest.raises(ValueError, match=str(path)) as e:
        XCS.from_file(path)
    assert named in str(e.value) or "n_inputs" in named


def test_row6_a_good_model_file_still_loads(tmp_path, saved_xcs):
    path = tmp_path / "good.json"
    path.write_text(json.dumps(saved_xcs))
    assert XCS.from_file(path).to_dict() == saved_xcs
    big = XCS(4, 500, XCSConfig(N=600), seed=0)  # more actions than the default N = 400
    big.act([0, 1, 1, 0], True)
    big.save(path)
    assert XCS.from_file(path).to_dict() == big.to_dict()


@pytest.mark.parametrize("reward", [1e308, -1e308, 2 * REWARD_LIMIT, float("inf"), "abc"])
def test_row6_rewards_whose_squares_overflow_are_refused(reward):
    with pytest.raises(ValueError, match="reward"):
        bounded_reward(reward)
    q = QTable(3, 2)
    with pytest.raises(ValueError, match="reward"):
        q.learn([0, 1, 0], 0, reward)
    assert q.updates == 0
    assert bounded_reward(REWARD_LIMIT) == REWARD_LIMIT == -bounded_reward(-REWARD_LIMIT)


def test_row6_reward_scale_parameters_are_bounded():
    with pytest.raises(ValueError, match="p_init"):
        XCSConfig(p_init=1e308)
    with pytest.raises(ValueError, match="epsilon_init"):
        XCSConfig(epsilon_init=1e300)
    with pytest.raises(ValueError, match="q_init"):
        QTableParams(q_init=-1e308)


class HugeRewardEnv(gym.Env):
    """One step, reward 1e308: a user's env whose rewards would turn the population NaN."""

    def __init__(self, reward: float = 1e308):
        self.observation_space = spaces.MultiBinary(3)
        self.action_space = spaces.Discrete(2)
        self.reward = reward

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.np_random.integers(0, 2, 3, dtype=np.int8), {}

    def step(self, action):
        return np.zeros(3, dtype=np.int8), self.reward, True, False, {}


def test_row6_a_run_whose_env_gives_huge_rewards_is_stopped(tmp_path, capsys):
    if "sgxcs_test/HugeReward-v0" not in gym.registry:
        gym.register("sgxcs_test/HugeReward-v0", entry_point=HugeRewardEnv)
    config = tmp_path / "huge.toml"
    config.write_text('[run]\nenv = "sgxcs_test/HugeReward-v0"\nproblems = 10\n\n'
                      '[task]\nmodel = "xcs"\nN = 50\n')  # fmt: skip
    out = tmp_path / "o"
    refused(capsys, ["run", str(config), "--out", str(out), "--quiet"], "reward", "1e+308")
    no_final_files(out)
    assert main(["run", str(config), "--out", str(tmp_path / "ok"), "--quiet",
                 "--set", "env.reward=1000.0"]) == 0  # fmt: skip


# -- row 7: clear messages ---------------------------------------------------------------------


def test_row7_a_negative_seed_names_the_option(tmp_path, capsys):
    refused(capsys, run_args(tmp_path / "o", "--seed", "-1"), "--seed -1", ">= 0")
    assert not (tmp_path / "o").exists()
    refused(capsys, ["reproduce", "--runs", "0", "--out", str(tmp_path / "r")], "--runs 0")


@pytest.mark.parametrize("text", ['{"format": "sgxcs.xcs", "n_in', "", "\x00\xff", "[1]"])
def test_row7_a_corrupt_model_file_names_its_path(tmp_path, text):
    path = tmp_path / "corrupt.json"
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(ValueError, match=str(path)):
        XCS.from_file(path)
    with pytest.raises(ValueError, match=str(path)):
        XCS(6, 2).load(path)
    with pytest.raises(ValueError, match=str(tmp_path / "none.json")):
        XCS.from_file(tmp_path / "none.json")


def test_row7_a_garbage_trials_csv_names_the_file(reproduction, tmp_path, capsys):
    root = copy_of(reproduction, tmp_path)
    trials = results.run_dir(root, "buttons_xcs", 0) / "trials.csv"
    trials.write_bytes(b"\x00garbage\xff\n" * 61)
    refused(capsys, ["figures", str(root)], str(trials))
    for text, named in (
        ("x,y\n1,2\n", "expected the columns"),
        ("problem,mode,steps,reward,optimal,macro,micro,signals\n0,explore,1,abc,0,1,1,0\n",
         "line 2: reward='abc'"),
        ("problem,mode,steps,reward,optimal,macro,micro,signals\n0,fly,1,0,0,1,1,0\n", "fly"),
    ):  # fmt: skip
        trials.write_text(text)
        with pytest.raises(ValueError, match=str(trials)) as e:
            read_trials(trials)
        assert named in str(e.value)


def test_row1_a_replaced_run_leaves_no_file_of_the_old_one(tmp_path):
    from experiments.run import config as cfg
    from experiments.run.execute import execute

    out = tmp_path / "c"
    sgxcs = cfg.load("buttons_sgxcs", ["run.problems=20"])
    execute(sgxcs, 0, out, progress=False)
    assert (out / "social_model.json").exists() and (out / "contingency.json").exists()
    xcs = cfg.load("buttons_xcs", ["run.problems=20"])
    with pytest.raises(ValueError, match="another config or seed"):
        execute(xcs, 0, out, progress=False)
    execute(xcs, 0, out, progress=False, replace=True)  # as a reproduction whose models changed
    assert not (out / "social_model.json").exists() and not (out / "contingency.json").exists()
    assert runfolder.verify(out, xcs, 0).status == "ok"


def test_row2_reproduce_refuses_a_model_it_cannot_build_before_writing(tmp_path, capsys):
    out = tmp_path / "r"
    argv = ["reproduce", "--models", "xcs", "sgxcs:social.N=3", "--runs", "1", "--problems", "20",
            "--quiet", "--out", str(out)]  # fmt: skip
    refused(capsys, argv, "model 'sgxcs:social.N=3'", "N=3")
    assert not out.exists()


def test_row2_a_tournament_too_small_to_ever_draw_is_refused():
    # tournament selection redraws until a classifier enters: ~1/tau rounds in one compiled call
    with pytest.raises(ValueError, match=r"tournament_size=1e-12 .*\[0.01, 1\]"):
        XCSConfig(selection="tournament", tournament_size=1e-12)
    x = XCS(6, 2, XCSConfig(N=50, selection="tournament", tournament_size=0.01, theta_ga=0.0))
    rng = np.random.default_rng(0)
    for _ in range(300):
        s = rng.integers(0, 2, 6)
        x.learn(s, x.act(s, True), 1000.0 * float(s[0]))
    assert x.micro_size() <= 50


def test_row5_a_config_that_is_a_folder_or_not_text_is_refused(tmp_path, capsys):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    for config in (tmp_path, binary):
        refused(capsys, ["run", str(config), "--out", str(tmp_path / "o"), "--quiet"],
                f"config {config}")  # fmt: skip
