"""The one study engine: `sgxcs reproduce` and `sgxcs sweep paper` are the same study (the same
runs, byte-identical trials.csv), a reproduction folder written before the page was named in its
manifest resumes without recomputing, and `sgxcs reproduce --backend ray` gives the local run's
files (skipped without Ray outside CI)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from experiments.api import reproduce, run_study
from experiments.cli import main
from experiments.paper import results
from experiments.study.spec import load_spec

TINY = {"runs": 2, "problems": 150, "window": 10, "smooth": 10}
MODELS = ["xcs", "sgxcs_terminal"]


def trials(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.glob("runs/*/*/trials.csv")}


@pytest.fixture(scope="module")
def local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local") / "r"
    result = reproduce(out, MODELS, jobs=2, **TINY)
    assert result["timing"]["runs_computed"] == 4
    return out


def test_the_paper_study_is_the_reproduction(local, tmp_path):
    spec = load_spec("paper", 2, ["run.problems=150", "run.window=10"])
    assert spec.page == "paper" and [c.key for c in spec.cells][0] == "buttons_xcs"
    spec_file = tmp_path / "p.toml"
    spec_file.write_text(
        '[sweep]\npage = "paper"\nmodels = ["xcs", "sgxcs_terminal"]\nseeds = 2\nsmooth = 10\n'
        "[fixed]\nrun.problems = 150\nrun.window = 10\n"
    )
    result = run_study(spec_file, tmp_path / "s", jobs=2)
    assert result["timing"]["runs_computed"] == 4
    assert trials(tmp_path / "s") == trials(local) and len(trials(local)) == 4
    assert (tmp_path / "s" / "summary.json").read_bytes() == (local / "summary.json").read_bytes()
    manifest = json.loads((tmp_path / "s" / results.MANIFEST).read_text())
    assert manifest["page"] == "paper"


def test_an_older_reproduction_resumes_without_recomputing(local, tmp_path, capsys):
    old = tmp_path / "old"
    shutil.copytree(local, old)
    manifest = json.loads((old / results.MANIFEST).read_text())
    del manifest["page"]  # as the reproductions before the one engine wrote it
    (old / results.MANIFEST).write_text(json.dumps(manifest, indent=2))
    assert main(["figures", str(old)]) == 0
    assert capsys.readouterr().out.strip().endswith(f"report: {old / 'report.md'}")
    argv = ["reproduce", "--models", *MODELS, "--runs", "2", "--problems", "150", "--window",
            "10", "--smooth", "10", "--quiet", "--jobs", "1", "--out", str(old),
            "--json"]  # fmt: skip
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["runs_computed"] == 0 and printed["runs_skipped"] == 4
    assert trials(old) == trials(local)


def test_reproduce_prints_a_few_lines_and_the_report(local, capsys):
    argv = ["figures", str(local)]
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) <= 6 and lines[-1] == f"report: {local / 'report.md'}"


def test_reproduce_on_ray_gives_the_local_files(local, tmp_path):
    if not os.environ.get("CI"):
        pytest.importorskip("ray")
    argv = ["reproduce", "--models", *MODELS, "--runs", "2", "--problems", "150", "--window",
            "10", "--smooth", "10", "--quiet", "--jobs", "2", "--backend", "ray",
            "--retries", "1", "--out", str(tmp_path / "ray")]  # fmt: skip
    assert main(argv) == 0
    assert trials(tmp_path / "ray") == trials(local)
    timing = json.loads((tmp_path / "ray" / "timing.json").read_text())
    assert timing["invocations"][-1]["backend"]["backend"] == "ray"
    summary = json.loads((tmp_path / "ray" / "summary.json").read_text())
    assert summary == json.loads((local / "summary.json").read_text())
