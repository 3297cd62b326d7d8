"""Issue 9, Ctrl-C: a real SIGINT stops ``sgxcs run`` between two steps, keeps the rows so far in
``trials.csv.partial``, exits with code 130 and says so in one line, without a traceback; and
stops ``sgxcs reproduce`` with its worker processes the same way.

Issue 20, row 14: the count in that line is the partial file's, wherever the interrupt lands
(between a Trial and its line too: tested deterministically below). The time bounds are loose
(CI runs on a busy machine): a run stops in well under a second on an idle one; what is checked
here is that it stops at once rather than finishing or hanging."""

from __future__ import annotations

import glob
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.run.config import load
from experiments.run.execute import Interrupted, _whole_rows, execute
from experiments.run.trials import COLUMNS, Trial, read_trials

REPO = Path(__file__).resolve().parents[1]
#: Generous: under a second on an idle machine; the run itself has 10**8 problems (hours).
STOP_S = 30.0
#: The time a run may take to start writing rows (imports, compiling) on a loaded machine.
START_S = 600.0


@pytest.fixture
def start():
    """Start ``sgxcs ARGV...``; whatever a test leaves running (a failed assertion) is killed."""
    procs: list[subprocess.Popen] = []

    def start(*argv: str) -> subprocess.Popen:
        procs.append(subprocess.Popen([sys.executable, "-m", "experiments", *argv], cwd=REPO,
                                      text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE))
        return procs[-1]

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def wait_for(condition, proc: subprocess.Popen, seconds: float = START_S) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run did not start in time"
        time.sleep(0.02)


def interrupt(proc: subprocess.Popen) -> tuple[float, str, str]:
    """SIGINT, then the seconds until the process ended, its stdout and its stderr."""
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=START_S)
    return time.monotonic() - sent, out, err


def test_ctrl_c_stops_a_run_within_a_second_keeping_its_rows(tmp_path, start):
    out = tmp_path / "run"
    partial = out / "trials.csv.partial"
    proc = start("run", "mux6", "--set", "run.problems=100000000", "--quiet", "--out", str(out))
    wait_for(lambda: partial.exists() and partial.stat().st_size > 20_000, proc)
    before = partial.stat().st_size
    seconds, stdout, stderr = interrupt(proc)
    assert proc.returncode == 130
    assert seconds < STOP_S, f"stopped {seconds:.2f} s after Ctrl-C"
    assert stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert lines[0].startswith("sgxcs: interrupted after ") and str(partial) in lines[0]
    # the rows so far, every one whole, in order, with the header
    assert partial.stat().st_size >= before
    rows = read_trials(partial)
    assert list(rows[0]) == list(COLUMNS)
    assert [r["problem"] for r in rows] == list(range(len(rows)))
    assert f"after {len(rows)} problems" in lines[0]
    assert sorted(p.name for p in out.iterdir()) == [".lock", ".sgxcs.json", "trials.csv.partial"]


def test_ctrl_c_stops_a_reproduction_and_its_workers(tmp_path, start, monkeypatch):
    out = tmp_path / "repro"
    scratch = tmp_path / "scratch"  # the study engine's workers run in temporary folders there
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))
    proc = start("reproduce", "--models", "xcs", "--runs", "2", "--problems", "100000000",
                 "--jobs", "2", "--quiet", "--out", str(out))  # fmt: skip
    pattern = str(scratch / "sgxcs-sweep-*" / "trials.csv.partial")
    wait_for(lambda: len(glob.glob(pattern)) == 2, proc)
    seconds, stdout, stderr = interrupt(proc)
    assert proc.returncode == 130
    assert seconds < STOP_S, f"stopped {seconds:.2f} s after Ctrl-C"
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sgxcs: interrupted"), stderr
    assert "Traceback" not in stderr
    # the workers are gone: nothing grows any more
    sizes = {p: os.path.getsize(p) for p in glob.glob(pattern)}
    time.sleep(0.5)
    assert {p: os.path.getsize(p) for p in glob.glob(pattern)} == sizes
    assert not list(out.glob("runs/*/*/summary.json"))
    assert not glob.glob(str(scratch / "sgxcs-sweep-*"))  # their temporary folders removed


@pytest.mark.parametrize("where", ["line", "on_trial"])
@pytest.mark.parametrize("at", [0, 1, 57])
def test_the_count_of_an_interrupted_run_is_its_files_rows(tmp_path, monkeypatch, where, at):
    """An interrupt between a Trial and its line (``line``), or after the line is written
    (``on_trial``): the message's count and the partial file's rows agree."""
    calls = [0]

    def hit() -> None:
        calls[0] += 1
        if calls[0] == at + 1:
            raise KeyboardInterrupt

    if where == "line":
        real = Trial.line
        monkeypatch.setattr(Trial, "line", lambda self: (hit(), real(self))[1])
        on_trial = None
    else:
        on_trial = lambda _trial: hit()  # noqa: E731
    config = load("mux6", ["run.problems=1000"])
    out = tmp_path / "run"
    with pytest.raises(Interrupted) as e:
        execute(config, 1, out, progress=False, on_trial=on_trial)
    rows = read_trials(out / "trials.csv.partial") if at or where == "on_trial" else []
    kept = at if where == "line" else at + 1
    assert e.value.rows == len(rows) == kept
    assert f"after {kept} problems" in str(e.value)
    assert [r["problem"] for r in rows] == list(range(kept))


def test_a_partial_line_is_cut_back_to_the_last_whole_row(tmp_path):
    partial = tmp_path / "trials.csv.partial"
    partial.write_bytes(b",".join(c.encode() for c in COLUMNS) + b"\n0,explore,1,0,0,1,1,0\n1,exp")
    assert _whole_rows(partial) == 1
    assert partial.read_bytes().endswith(b"0,explore,1,0,0,1,1,0\n")
    partial.write_bytes(b"problem")  # not even the header: nothing kept
    assert _whole_rows(partial) == 0
