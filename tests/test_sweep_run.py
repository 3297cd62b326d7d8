"""`sgxcs sweep` end to end on a small grid: the files, the tidy table against the runs, runs
that are ordinary `sgxcs run` runs, a changed spec, failed runs and dead workers, and
resumption after a real SIGKILL (nothing lost, nothing redone that had finished)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.analysis import plots
from experiments.api import run_study
from experiments.cli import main
from experiments.run.execute import execute
from experiments.run.metrics import convergence_problem
from experiments.run.trials import read_trials
from experiments.study import folder as layout
from experiments.study.backends import LocalBackend, Task
from experiments.study.compute import compute_safe
from experiments.study.spec import load_spec

REPO = Path(__file__).resolve().parents[1]
SPEC = """
[sweep]
base = "buttons_sgxcs_qvalue"
seeds = 2
reference = { teacher.engagement = 1, teacher.consistency = 1 }
[fixed]
run.problems = 400
run.window = 20
[axes]
teacher.engagement = [1, 0.1]
teacher.consistency = [1, 0.8]
"""
N_RUNS = 8


def write_spec(folder: Path, text: str = SPEC) -> Path:
    path = folder / "grid.toml"
    path.write_text(text)
    return path


def command(spec: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "experiments",
        "sweep",
        str(spec),
        "--jobs",
        "2",
        "--quiet",
        "--out",
        str(out),
        *extra,
    ]


def finished(root: Path) -> list[Path]:
    return sorted(root.glob("runs/*/seed*/summary.json"))


def every_trials(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.glob("runs/*/*/trials.csv")}


def leftovers(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.name.endswith((".tmp", ".partial"))]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """An uninterrupted sweep of the small grid (local backend, 2 workers)."""
    tmp = tmp_path_factory.mktemp("sweep")
    out = tmp / "out"
    subprocess.run(
        command(write_spec(tmp), out), cwd=REPO, check=True, capture_output=True, timeout=900
    )
    return out


def test_a_sweep_writes_every_file(reference):
    root = reference
    for name in (
        "sweep.json",
        "table.csv",
        "cells.csv",
        "summary.json",
        "timing.json",
        "report.md",
        plots.CELLS_FIG,
        plots.HEATMAP,
        plots.LOAD,
        plots.lines_name("teacher.engagement"),
        plots.lines_name("teacher.consistency"),
    ):
        assert (root / name).stat().st_size > 0, name
    for png in root.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(finished(root)) == N_RUNS
    assert len(list(root.glob("configs/*.toml"))) == 4
    assert leftovers(root) == []
    report = (root / "report.md").read_text()
    for text in (
        "Reference cell",
        "Holm",
        "fig_heatmap.png",
        "fig_interaction_load.png",
        "pandas.read_csv",
        "Wall time",
    ):
        assert text in report
    (timing,) = json.loads((root / "timing.json").read_text())["invocations"]
    assert timing["runs_computed"] == N_RUNS and timing["runs_skipped"] == 0
    assert timing["backend"]["backend"] == "local"


def test_each_run_is_the_run_of_its_cell_config(reference, tmp_path):
    manifest = layout.read_manifest(reference)
    cell = layout.cells_of(manifest)[3]
    execute(cell.config, 1, tmp_path, progress=False)
    run = layout.run_dir(reference, cell.key, 1)
    assert (run / "trials.csv").read_bytes() == (tmp_path / "trials.csv").read_bytes()
    for name in ("task_model.json", "social_model.json", "contingency.json"):
        assert (run / name).read_bytes() == (tmp_path / name).read_bytes()
    saved = (reference / "configs" / f"{cell.key}.toml").read_text()
    assert "engagement = 0.1" in saved and "consistency = 0.8" in saved


def test_the_table_has_one_row_per_run_computed_from_its_trials(reference):
    with open(reference / "table.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == N_RUNS
    assert list(rows[0])[:4] == ["cell", "teacher.engagement", "teacher.consistency", "seed"]
    for r in rows:
        run = layout.run_dir(reference, r["cell"], int(r["seed"]))
        trials = read_trials(run / "trials.csv")
        conv = convergence_problem(trials, 20)
        assert r["status"] == "ok" and r["error"] == ""
        assert r["problems_to_convergence"] == ("" if conv is None else str(conv))
        assert int(r["signals_total"]) == trials[-1]["signals"]
        assert int(r["final_macro"]) == trials[-1]["macro"]
        if conv is not None:
            assert int(r["signals_to_convergence"]) == trials[conv - 1]["signals"]
        test = [t["steps"] for t in trials if t["mode"] == "exploit"][-20:]
        assert float(r["final_steps"]) == pytest.approx(sum(test) / len(test))
        assert float(r["wall_s"]) > 0
    # engagement 0.1 gives about a tenth of the signals of engagement 1
    signals = {
        (r["teacher.engagement"], r["seed"]): int(r["signals_total"])
        for r in rows
        if r["teacher.consistency"] == "1"
    }
    assert signals[("0.1", "0")] < 0.3 * signals[("1", "0")]
    summary = json.loads((reference / "summary.json").read_text())
    cells = {c["cell"]: c for c in summary["cells"]}
    ref = cells["teacher.engagement=1,teacher.consistency=1"]
    assert ref["reference"] is True and ref.get("p") is None
    others = [c for c in cells.values() if not c["reference"]]
    assert all(c["runs"] == 2 and 0 <= c["a12"] <= 1 for c in others)
    assert all(c["p_holm"] >= c["p"] for c in others)


def test_figures_redraws_a_sweep_from_its_runs(reference, tmp_path, capsys):
    root = tmp_path / "copy"
    subprocess.run(["cp", "-a", str(reference), str(root)], check=True)
    before = {p: p.stat().st_mtime_ns for p in root.glob("runs/**/*.*")}
    table = (root / "table.csv").read_bytes()
    for name in ("table.csv", "cells.csv", "report.md", plots.HEATMAP):
        (root / name).unlink()
    assert main(["figures", str(root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"]["done"] == N_RUNS
    assert (root / "table.csv").read_bytes() == table
    for name in ("cells.csv", "report.md", plots.HEATMAP):
        assert (root / name).exists()
    assert {p: p.stat().st_mtime_ns for p in root.glob("runs/**/*.*")} == before
    assert main(["figures", str(root), "--window", "5"]) == 2


def test_a_changed_spec_never_mixes_with_old_results(reference, tmp_path, capsys):
    root = tmp_path / "copy"
    subprocess.run(["cp", "-a", str(reference), str(root)], check=True)
    spec = write_spec(tmp_path, SPEC.replace("run.problems = 400", "run.problems = 300"))
    assert main(["sweep", str(spec), "--out", str(root), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "another config" in err and "run.problems: 400 -> 300" in err
    # fewer cells and one more seed: the old runs of the kept cells count, the rest is left
    # alone and reported; only the new seed's runs are computed
    grown = SPEC.replace("seeds = 2", "seeds = 3").replace("[1, 0.8]", "[1]")
    spec = write_spec(tmp_path, grown)
    argv = ["sweep", str(spec), "--out", str(root), "--quiet", "--jobs", "1", "--json"]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["runs_skipped"] == 4 and printed["runs_computed"] == 2
    summary = json.loads((root / "summary.json").read_text())
    assert len(summary["runs"]["not_in_spec"]) == 4
    assert "not runs of this spec" in (root / "report.md").read_text()


def test_killed_and_restarted_finishes_only_the_missing_runs(reference, tmp_path):
    out = tmp_path / "killed"
    cmd = command(write_spec(tmp_path), out)
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600
        while not finished(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=900)
    done = finished(out)
    assert 1 <= len(done) < N_RUNS, "the kill came too late or too early to test resumption"
    time.sleep(0.5)  # the workers died with the driver: nothing grows any more
    sizes = {p: p.stat().st_size for p in out.rglob("*") if p.is_file()}
    time.sleep(0.5)
    assert {p: p.stat().st_size for p in out.rglob("*") if p.is_file()} == sizes
    for p in out.glob("runs/*/*/trials.csv"):
        assert len(p.read_text().splitlines()) == 401  # never half-written
    kept = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for s in done for p in s.parent.iterdir()}

    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, timeout=900)

    for p, stamp in kept.items():  # nothing that had finished was redone or rewritten
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp, p
    (timing,) = json.loads((out / "timing.json").read_text())["invocations"]
    assert timing["runs_skipped"] == len(done)
    assert timing["runs_computed"] == N_RUNS - len(done)
    assert every_trials(out) == every_trials(reference)  # nothing lost: byte-identical
    assert (out / "table.csv").read_text().count("\n") == N_RUNS + 1
    assert leftovers(out) == []


# -- failures and dead workers (the backend, with stand-in work functions) -------------------


def fail_on_seed_1(config, seed):
    if seed == 1:
        raise RuntimeError("a run that fails")
    return compute_safe(config, seed)


def die_once_on_seed_1(config, seed):
    marker = Path(os.environ["SGXCS_TEST_MARKER"])
    if seed == 1 and not marker.exists():
        marker.touch()
        os._exit(3)  # the worker process dies mid-run
    return {"ok": True, "files": {"seed": str(seed).encode()}, "wall_s": 0.0}


def die_always_on_seed_1(config, seed):
    if seed == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"ok": True, "files": {}, "wall_s": 0.0}


def test_a_dead_worker_is_replaced_and_its_run_retried(tmp_path, monkeypatch):
    monkeypatch.setenv("SGXCS_TEST_MARKER", str(tmp_path / "died"))
    results = {}
    tasks = [Task("k", {}, s) for s in range(4)]
    LocalBackend(2, retries=1, work=die_once_on_seed_1).run(
        tasks, lambda t, out: results.__setitem__(t.seed, out)
    )
    assert (tmp_path / "died").exists()
    assert sorted(results) == [0, 1, 2, 3] and all(r["ok"] for r in results.values())
    assert results[1]["attempts"] == 2 and results[1]["files"] == {"seed": b"1"}
    assert {results[s]["attempts"] for s in (0, 2, 3)} == {1}

    results.clear()
    LocalBackend(2, retries=2, work=die_always_on_seed_1).run(
        tasks, lambda t, out: results.__setitem__(t.seed, out)
    )
    assert sorted(results) == [0, 1, 2, 3]
    assert not results[1]["ok"] and results[1]["attempts"] == 3
    assert "died (exit code -9)" in results[1]["error"]
    assert all(results[s]["ok"] for s in (0, 2, 3))


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    spec = load_spec(write_spec(tmp_path), overrides=["run.problems=60"])
    root = tmp_path / "out"
    run_study(spec, root, LocalBackend(2, work=fail_on_seed_1), progress=False)
    with open(root / "table.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == N_RUNS
    assert {r["status"] for r in rows if r["seed"] == "0"} == {"ok"}
    failed = [r for r in rows if r["seed"] == "1"]
    assert {r["status"] for r in failed} == {"failed"}
    assert all("RuntimeError: a run that fails" in r["error"] for r in failed)
    record = json.loads((layout.run_dir(root, rows[1]["cell"], 1) / "error.json").read_text())
    assert "Traceback" in record["traceback"] and record["seed"] == 1
    assert "## Failed runs" in (root / "report.md").read_text()
    # the same command again retries the failed runs only; success removes the record
    result = run_study(spec, root, LocalBackend(2), progress=False)
    assert result["timing"]["runs_skipped"] == 4 and result["timing"]["runs_computed"] == 4
    assert not list(root.glob("runs/*/*/error.json"))
    assert result["summary"]["runs"]["failed"] == 0
