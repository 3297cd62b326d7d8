"""A newcomer's path: "add a reading of line 11 and measure it at 5 and 7 buttons" is one
function registered as a reading (``sgxcs.agent.BOOTSTRAP_ACTIONS``), a config that names it and
a study spec, here written into a tmp dir and run through ``experiments.api.run_study``."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from experiments.api import run_study
from experiments.run import config as cfg
from experiments.study.backends import InProcessBackend
from sgxcs import agent

CALLS = {"n": 0}


def press_only(sga, s_state, pred, values, mask: np.ndarray) -> np.ndarray:
    """A reading of line 11: bootstrap the last action only (the button task's press)."""
    CALLS["n"] += 1
    only = np.zeros_like(mask)
    only[-1] = True
    return mask & only


@pytest.fixture
def reading():
    agent.BOOTSTRAP_ACTIONS["press_only"] = press_only  # file 1: the reading
    yield
    del agent.BOOTSTRAP_ACTIONS["press_only"]


def test_a_new_reading_measured_at_5_and_7_buttons(reading, tmp_path):
    # the config: the paper's SGXCS with the new reading
    base = (cfg.CONFIG_DIR / "buttons_sgxcs.toml").read_text()
    assert "[agent]" in base
    (tmp_path / "buttons_sgxcs_press.toml").write_text(
        base.replace("[agent]", '[agent]\nbootstrap_actions = "press_only"')
    )
    config = cfg.load(tmp_path / "buttons_sgxcs_press.toml")
    assert config["agent"]["bootstrap_actions"] == "press_only"
    # file 2: the study, the new model beside XCS at 5 and 7 buttons
    spec = tmp_path / "press.toml"
    spec.write_text(
        f"""
[sweep]
models = ["xcs", "{tmp_path / 'buttons_sgxcs_press.toml'}"]
seeds = 1
reference = {{ model = "xcs" }}

[fixed]
run.problems = 120
run.window = 10

[axes]
sizes = [{{ env.n_buttons = 5 }}, {{ env.n_buttons = 7 }}]
"""
    )
    result = run_study(spec, tmp_path / "out", InProcessBackend())
    assert CALLS["n"] > 0  # the reading ran
    cells = {c["label"]: c for c in result["summary"]["cells"]}
    assert set(cells) == {
        "buttons_xcs, sizes=n_buttons=5",
        "buttons_xcs, sizes=n_buttons=7",
        "buttons_sgxcs_press, sizes=n_buttons=5",
        "buttons_sgxcs_press, sizes=n_buttons=7",
    }
    with open(tmp_path / "out" / "cells.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["sizes"] for r in rows} == {"n_buttons=5", "n_buttons=7"}
    assert all(c["runs"] == 1 for c in cells.values())


def test_an_unknown_reading_is_refused_naming_it(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nmodels = ["sgxcs:agent.bootstrap_actions=press_only"]\nseeds = 1\n')
    with pytest.raises(ValueError, match="press_only"):
        run_study(spec, tmp_path / "o", InProcessBackend())
    assert not (tmp_path / "o").exists()
