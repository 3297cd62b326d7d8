"""The compiled pass over a trials.csv (``columns._strict_rows``) takes the runner's rows and
nothing else, and where it takes a body its table is numpy ``loadtxt``'s, number for number
(``columns._loadtxt``, the path it stands in front of)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.analysis import columns
from experiments.run import config as cfg
from experiments.run.execute import execute
from experiments.run.trials import COLUMNS

HEADER = (",".join(COLUMNS) + "\n").encode()


def strict(body: bytes) -> tuple[np.ndarray, bool]:
    raw = np.frombuffer(body, dtype=np.uint8)
    return columns._strict_rows(raw, len(COLUMNS), columns._MODE, *columns._WORDS)


def same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """The same table, signs of zeros included (or both refused)."""
    if a is None or b is None:
        return a is None and b is None
    return (
        a.dtype == b.dtype == np.float64
        and a.shape == b.shape
        and np.array_equal(a, b)
        and np.array_equal(np.signbit(a), np.signbit(b))
    )


@pytest.mark.parametrize("name", ["buttons_sgxcs", "buttons_rbxcs_terminal"])
def test_a_runs_rows_take_the_compiled_pass_and_give_loadtxts_table(tmp_path, name):
    config = cfg.load(name, ["run.problems=400", "run.window=20"])
    execute(config, 2, tmp_path, progress=False)
    data = (tmp_path / "trials.csv").read_bytes()
    body = data[len(HEADER) :]
    table, ok = strict(body)
    assert ok and table.shape == (400, len(COLUMNS))
    assert (table[:, columns._MODE] == np.arange(400) % 2).all()  # explore first, alternating
    assert same(table, columns._loadtxt(body))
    assert same(columns._parse(data), table)


@pytest.mark.parametrize(
    "body",
    [
        b"0,explore,1,-1000,0,2,3,4\n",
        b"0,exploit,1,-0,0,2,3,4\n-0,explore,0,0,0,0,0,0\n",  # -0 is 0, as an int64 is
        b"0,explore,1,5,0,2,3,4\n1,exploit,2,007,1,2,3,4\n",  # leading zeros
        b"0,exploit,1,123456789012345678,0,2,3,4\n",  # 18 digits: exact in int64
    ],
)
def test_integer_rows_are_read_by_the_compiled_pass_as_loadtxt_reads_them(body):
    table, ok = strict(body)
    assert ok
    assert same(table, columns._loadtxt(body))
    assert same(columns._parse(HEADER + body), table)


@pytest.mark.parametrize(
    "body",
    [
        b"0,exploit,1,+5,0,2,3,4\n",  # a plus sign
        b"0,exploit,1,5,0,2,3,4",  # the last line without its end
        b"0,exploit,1,5,0,2,3,4\r\n",  # a carriage return
        b"0,exploit,1, 5,0,2,3,4\n",  # a space
        b"0,exploit,1,5.5,0,2,3,4\n",  # a fraction
        b"0,exploit,1,1e3,0,2,3,4\n",
        b"0,exploix,1,5,0,2,3,4\n",  # not a mode word
        b"0,1,1,5,0,2,3,4\n",  # a number where the mode goes
        b"0,exploit,1,5,0,2,3\n",  # a field missing
        b"0,exploit,1,5,0,2,3,4,5\n",  # one too many
        b"0,exploit,1,,0,2,3,4\n",  # an empty field
        b"0,exploit,1,-,0,2,3,4\n",
        b"0,exploit,1,--5,0,2,3,4\n",
        b"0,exploit,1,1234567890123456789,0,2,3,4\n",  # 19 digits
        b"0,explore,1,5,0,2,3,4\n\n",  # a blank line
        b"0,explore,1,5,0,2,3,4\n1,exploit,2,7,1,2,3,exploit\n",  # a word moved
        b"0,explore\n",
    ],
)
def test_anything_else_goes_to_loadtxt_and_reads_as_before(body):
    table, ok = strict(body)
    assert not ok and table.size == 0
    assert same(columns._parse(HEADER + body), columns._loadtxt(body))
