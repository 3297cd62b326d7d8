"""A run's trials.csv read once as numpy columns (``experiments.analysis.columns``) gives the
numbers of the reference reader (``read_trials``), the run's convergence and finals as
``experiments.run.metrics`` counts them, and refuses what it refuses, naming the file."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.analysis.columns import NUMBERS, read_columns
from experiments.run import config as cfg
from experiments.run.execute import execute
from experiments.run.metrics import convergence_problem, final
from experiments.run.trials import COLUMNS, read_trials

HEADER = ",".join(COLUMNS) + "\n"


def same_as_reference(path) -> None:
    columns, rows = read_columns(path), read_trials(path)
    assert len(columns) == len(rows)
    for name in NUMBERS:
        column = getattr(columns, name)
        assert column.dtype == np.float64
        assert column.tolist() == [float(r[name]) for r in rows], name
    assert columns.exploit.tolist() == [r["mode"] == "exploit" for r in rows]
    for window in (1, 5, 20, 10**6):
        assert columns.convergence(window) == convergence_problem(rows, window)
        for name in ("steps", "reward", "optimal"):
            assert columns.final(name, window) == final(rows, name, window)


@pytest.mark.parametrize("name", ["buttons_sgxcs", "mux6"])
def test_the_columns_of_a_run_are_the_reference_readers(tmp_path, name):
    config = cfg.load(name, ["run.problems=300", "run.window=20"])
    execute(config, 1, tmp_path, progress=False)
    same_as_reference(tmp_path / "trials.csv")


def test_fractional_numbers_and_a_single_row_are_read_as_the_reference_does(tmp_path):
    path = tmp_path / "trials.csv"
    for body in ("0,explore,3,-0.25,0,4,4,1\n1,exploit,2,1e3,1,4,5,1\n2,exploit,1,7,1,4,5,1\n",
                 "0,exploit,1,1000,1,1,1,0\n"):  # fmt: skip
        path.write_text(HEADER + body)
        same_as_reference(path)


@pytest.mark.parametrize(
    ("text", "said"),
    [
        ("x,y\n1,2\n", "expected the columns"),
        (HEADER, "expected the columns"),  # no row
        (HEADER + "0,explore,1,abc,0,1,1,0\n", "line 2: reward='abc'"),
        (HEADER + "0,fly,1,0,0,1,1,0\n", "mode='fly'"),
        (HEADER + "0,1,1,0,0,1,1,0\n", "mode='1'"),  # a number where the mode goes
        (HEADER + "0,exploit,1,0,0,1,1,0\n1,1,exploit,0,0,1,1,0\n", "line 3"),  # a word moved
        (HEADER + "0,explore,nan,0,0,1,1,0\n", "steps='nan'"),
        (HEADER + "0,explore,1,0,0,1,1\n", "line 2"),  # a field missing
    ],
)
def test_a_malformed_file_is_refused_as_the_reference_refuses_it(tmp_path, text, said):
    path = tmp_path / "trials.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=str(path)) as e:
        read_columns(path)
    assert said in str(e.value)
    with pytest.raises(ValueError, match=str(path)):
        read_trials(path)


def test_an_unreadable_file_is_refused_naming_it(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_bytes(b"\x00garbage\xff\n" * 3)
    with pytest.raises(ValueError, match=str(path)):
        read_columns(path)
    with pytest.raises(ValueError, match=str(tmp_path / "none.csv")):
        read_columns(tmp_path / "none.csv")
