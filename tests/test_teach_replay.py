"""A taught session's folder, and its replay by the recorded teacher (``[teacher] kind =
"recorded"``): the same config and seed give the same trials and models, byte for byte."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from teach_helpers import open_session, teach

from envs.recording import COLUMNS, read_signal_log
from envs.signals import Signal
from envs.teacher import RecordedTeacher
from experiments.cli import main
from experiments.run import config as cfg
from experiments.run.build import build
from experiments.run.loop import iterate


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    """A session of 24 problems taught rightly, through the session's messages."""
    out = tmp_path_factory.mktemp("teach") / "session"
    session = open_session(out)
    session.start()
    given = teach(session)
    assert session.join(120)
    return out, session, given


def test_the_folder_holds_every_signal_the_trials_and_the_models(taught):
    out, session, given = taught
    assert session.status == "ended", session.reason
    records = read_signal_log(out)
    assert [(r.call, r.signal.head, r.signal.pointing) for r in records] == given
    assert all(r.action >= 0 and r.time > 0 for r in records)
    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 24
    assert [r["mode"] for r in rows] == ["explore", "exploit"] * 12
    assert int(rows[-1]["signals"]) == len(given)
    for name in ("task_model.json", "social_model.json", "contingency.json", "replay.toml"):
        assert (out / name).exists(), name
    meta = json.loads((out / "session.json").read_text())
    assert meta["seed"] == 0 and meta["progress"]["problems"] == 24
    assert (out / "signals.csv").read_text().splitlines()[0] == ",".join(COLUMNS)


def test_replay_toml_reproduces_the_trials_and_models(taught, tmp_path):
    out, _, _ = taught
    code = main(["run", str(out / "replay.toml"), "--seed", "0", "--out", str(tmp_path / "r"),
                 "--quiet"])  # fmt: skip
    assert code == 0
    assert (tmp_path / "r" / "trials.csv").read_bytes() == (out / "trials.csv").read_bytes()
    for name in ("task_model.json", "social_model.json", "contingency.json"):
        assert (tmp_path / "r" / name).read_bytes() == (out / name).read_bytes(), name


def test_a_recorded_teacher_in_another_seed_falls_back_to_the_persons_answers(taught):
    out, _, _ = taught
    config = cfg.load("buttons_sgxcs", ["run.problems=40", "teacher.kind=recorded",
                                        f"teacher.path={out}"])  # fmt: skip
    a = [t.row() for t in iterate(build(config, 3))]
    b = [t.row() for t in iterate(build(config, 3))]
    assert a == b  # reproducible
    assert a[-1][-1] > 0  # it signalled where the person had
    teacher = RecordedTeacher(out, replay="state")
    r = teacher.records[0]
    assert teacher.signal(np.array(r.state)) == r.signal
    assert teacher.signal(np.array([9, 9, 9])) is None  # a state the person never saw


def test_sequence_replay_gives_each_call_its_recorded_signal(taught):
    out, _, _ = taught
    teacher = RecordedTeacher(out / "signals.csv", n_buttons=5)
    for r in teacher.records:
        assert teacher.signal(np.array(r.state)) == r.signal
    assert teacher.signals_given == len(teacher.records)


def test_a_relative_path_is_relative_to_the_config_file(taught, tmp_path):
    out, _, _ = taught
    (tmp_path / "c.toml").write_text(
        '[run]\nenv = "sgxcs/ButtonPress-v0"\nproblems = 2\n[social]\nmodel = "xcs"\n'
        f'[teacher]\nkind = "recorded"\npath = "{out.name}"\n'
    )
    assert cfg.load(tmp_path / "c.toml")["teacher"]["path"] == str(tmp_path / out.name)


def _log(tmp_path, *lines: str):
    path = tmp_path / "signals.csv"
    path.write_text(",".join(COLUMNS) + "\n" + "".join(line + "\n" for line in lines))
    return path


def test_a_torn_last_line_is_not_part_of_the_recording(tmp_path):
    path = _log(tmp_path, "0,0,0,1.0,0.5,1,2,3,nod,4,0")
    path.write_text(path.read_text() + "1,0,1,2.0,0.5,1,2")
    records = read_signal_log(path)
    assert len(records) == 1 and records[0].signal == Signal("nod", 4)


@pytest.mark.parametrize(
    "line, expected",
    [
        ("0,0,0,1.0,0.5,1,2,3,wave,4,0", "head 'wave'"),
        ("0,0,0,1.0,0.5,1,2,3,nod,,0", "pointing ''"),
        ("0,0,0,1.0,0.5,1,2,3,none,2,0", "head 'none' with pointing"),
        ("0,0,0,x,0.5,1,2,3,nod,4,0", "not a number"),
        ("0,0,0,1.0,0.5,1,2,3,nod,4", "10 fields; expected 11"),
        ("1,0,0,1.0,0.5,1,2,3,nod,4,0", "call 1; expected 0"),
    ],
)
def test_a_malformed_recording_is_refused_naming_the_line(tmp_path, line, expected):
    path = _log(tmp_path, line)
    with pytest.raises(ValueError, match=expected) as e:
        read_signal_log(path)
    assert f"{path}:2" in str(e.value)


def test_a_recording_of_other_buttons_or_options_is_refused(tmp_path):
    path = _log(tmp_path, "0,0,0,1.0,0.5,1,2,7,nod,4,0")
    with pytest.raises(ValueError, match="beyond this task's 5 buttons"):
        RecordedTeacher(path, n_buttons=5)
    with pytest.raises(ValueError, match="replay='random'"):
        RecordedTeacher(path, replay="random")
    with pytest.raises(FileNotFoundError, match="no recorded session"):
        RecordedTeacher(tmp_path / "nowhere")
    config = cfg.load("buttons_sgxcs", ["teacher.kind=recorded", f"teacher.path={path}",
                                        "teacher.engagement=0.5"])  # fmt: skip
    with pytest.raises(ValueError, match="takes path .required. and replay"):
        build(config, 0)
    (tmp_path / "other.csv").write_text("a,b\n")
    with pytest.raises(ValueError, match="not a signals log"):
        read_signal_log(tmp_path / "other.csv")


def test_run_refuses_a_missing_recording_with_exit_2(tmp_path, capsys):
    sets = ["--set", "teacher.kind=recorded", "--set", f"teacher.path={tmp_path / 'none'}"]
    code = main(["run", "buttons_sgxcs", *sets, "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "no recorded session" in capsys.readouterr().err
