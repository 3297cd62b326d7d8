"""Any combination by config: task {xcs, dqn, qtable} x social {xcs, mlp} x contingency {counts,
learned} x mode {reward, qvalue} builds and runs; neural runs are reproducible from the seed on
the CPU; torch stays out of ``import sgxcs`` / ``import envs`` / ``import neural``."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_torch_is_imported_only_by_neural_submodules():
    code = (
        "import sys, sgxcs, envs, neural, sgxcs.qtable, sgxcs.agent, sgxcs.contingency\n"
        "from sgxcs import Prediction, AgentConfig\n"
        "heavy = sorted(m for m in ('torch', 'torchrl', 'tensordict') if m in sys.modules)\n"
        "assert not heavy, heavy\n"
        "import neural.dqn\n"
        "assert 'torch' in sys.modules and 'torchrl' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


torch = pytest.importorskip("torch")

from experiments.run import config as cfg  # noqa: E402
from experiments.run.build import build  # noqa: E402
from experiments.run.execute import execute  # noqa: E402
from experiments.run.loop import iterate  # noqa: E402

pytestmark = pytest.mark.neural

BASE = {
    "run": {"env": "sgxcs/ButtonPress-v0", "problems": 30, "name": "combo"},
    "env": {"n_buttons": 5},
    "teacher": {"kind": "paper"},
}
SMALL = {
    "xcs": {"model": "xcs", "preset": "najar2015", "N": 200},
    "dqn": {"model": "dqn", "learning_starts": 16},
    "qtable": {"model": "qtable"},
    "mlp": {"model": "mlp"},
}


def combo(task: str, social: str, contingency: str, mode: str) -> dict:
    return cfg.resolve({**BASE, "task": SMALL[task], "social": SMALL[social],
                        "contingency": {"model": contingency},
                        "agent": {"social_mode": mode}})  # fmt: skip


@pytest.mark.parametrize(
    "task,social,contingency,mode",
    list(itertools.product(["xcs", "dqn"], ["xcs", "mlp"], ["counts", "learned"],
                           ["reward", "qvalue"]))
    + [("qtable", "mlp", "counts", "qvalue"), ("qtable", "xcs", "learned", "reward")],
)  # fmt: skip
def test_every_combination_builds_and_runs(task, social, contingency, mode):
    config = combo(task, social, contingency, mode)
    run = build(config, seed=0)
    names = {
        "xcs": "XCS", "dqn": "DQN", "qtable": "QTable", "mlp": "SocialMLP",
        "counts": "CountContingency", "learned": "LearnedContingency",
    }  # fmt: skip
    assert type(run.agent.task_model).__name__ == names[task]
    assert type(run.agent.social_model).__name__ == names[social]
    assert type(run.agent.contingency).__name__ == names[contingency]
    trials = list(iterate(run))
    assert len(trials) == 30
    assert run.agent.bootstraps > 0  # the social model bootstrapped the task model


def test_neural_options_are_checked_by_name():
    config = combo("dqn", "mlp", "learned", "qvalue")
    config["task"]["epsilon_start"] = 1.0
    with pytest.raises(ValueError, match=r"unknown DQN parameter\(s\) \['epsilon_start'\]"):
        build(config, 0)
    config = combo("dqn", "mlp", "learned", "qvalue")
    config["contingency"]["max_dist"] = 1
    with pytest.raises(ValueError, match=r"learned contingency parameter\(s\) \['max_dist'\]"):
        build(config, 0)


@pytest.mark.parametrize("name", ["buttons_dqn_mlp", "buttons_sgxcs_learned"])
def test_neural_runs_are_reproducible_from_the_seed(name, tmp_path):
    config = cfg.load(name, ["run.problems=120"])
    rows = []
    for k, seed in enumerate((3, 3, 4)):
        execute(config, seed, tmp_path / str(k), progress=False)
        rows.append((tmp_path / str(k) / "trials.csv").read_text())
    assert rows[0] == rows[1]
    assert rows[0] != rows[2]


@pytest.mark.parametrize("name", ["buttons_dqn", "buttons_dqn_mlp", "buttons_dqn_mlp_qvalue",
                                  "buttons_qtable", "buttons_sgxcs_qvalue",
                                  "buttons_sgxcs_learned"])  # fmt: skip
def test_bundled_configs_load_and_build(name):
    build(cfg.load(name), seed=0)


def test_runner_saves_the_neural_models_and_they_load_back(tmp_path):
    from neural.dqn import DQN
    from neural.social import SocialMLP

    config = cfg.load("buttons_dqn_mlp", ["run.problems=60", "contingency.model=learned"])
    execute(config, 0, tmp_path, progress=False)
    run = build(config, 0)
    for _ in iterate(run):
        pass
    task, social = DQN(15, 6), SocialMLP(7, 6)
    task.load(tmp_path / "task_model.pt")
    social.load(tmp_path / "social_model.pt")
    x = run.encode_state(np.array([0, 0, 0]))
    np.testing.assert_array_equal(task.predict(x).system, run.agent.task_model.predict(x).system)
    s = run.encode_signal(run.teacher.correct_signal(np.array([0, 0, 0])))
    np.testing.assert_array_equal(
        social.predict(s).system, run.agent.social_model.predict(s).system
    )
    snapshot = json.loads((tmp_path / "contingency.json").read_text())
    assert snapshot["format"] == "sgxcs.learned_contingency.snapshot"
    assert len(snapshot["answers"]) == len(run.agent.contingency)
