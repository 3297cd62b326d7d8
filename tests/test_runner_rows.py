"""The runner's record of a problem: a Trial's line of trials.csv is what ``csv.writer`` would
write, a Trial reads like a row of that file, and the sizes every Trial records."""

import csv
import io

import pytest

from experiments.run import config as cfg
from experiments.run.build import build
from experiments.run.execute import execute
from experiments.run.metrics import headline
from experiments.run.trials import COLUMNS, Trial, read_trials
from experiments.teach.folder import trial_line


def _csv_line(row) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    return buf.getvalue()


@pytest.mark.parametrize(
    "reward",
    [0.0, 1000.0, -1.0, 1000.5, 0.1 + 0.2, -1e-05, 1e16, 123456789.125, -0.0, 1e-300, 7],
)
@pytest.mark.parametrize("mode", ["explore", "exploit"])
def test_a_trials_line_is_the_csv_writers_line_of_its_row(reward, mode):
    t = Trial(12, mode, 3, reward, 1, 40, 400, 17)
    assert t.line() == _csv_line(t.row())
    assert trial_line(t) == t.line()  # the teaching session writes the same lines
    # integral rewards are written as integers, the rest as Python writes a float
    written = str(int(reward)) if float(reward).is_integer() else repr(reward)
    assert t.line().split(",")[3] == written


def test_a_trial_reads_like_a_row_of_trials_csv():
    t = Trial(4, "exploit", 2, 1000.0, 1, 30, 300, 5)
    assert [t[k] for k in COLUMNS] == [4, "exploit", 2, 1000.0, 1, 30, 300, 5]
    assert t.get("micro") == 300 and t.get("nope", "x") == "x"
    with pytest.raises(KeyError, match="row"):
        t["row"]  # a method is not a column


def test_the_summarys_headline_from_trials_equals_the_one_from_the_file(tmp_path):
    config = cfg.load("mux6", ["run.problems=8000"])
    summary = execute(config, 1, tmp_path, progress=False)
    rows = read_trials(tmp_path / "trials.csv")
    assert summary["headline"] == headline("mux", rows, config["run"]["window"], 400)
    assert summary["headline"]["explore_problems_to_1000_correct"] is not None


def test_the_run_records_the_task_models_sizes():
    run = build(cfg.load("mux6", ["run.problems=10"]), 0)
    xcs = run.agent.task_model
    xcs.act([0, 1, 0, 1, 1, 0], True)  # covering fills the population
    assert run.sizes() == (xcs.size(), xcs.micro_size()) and xcs.size() > 0
