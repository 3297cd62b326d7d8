"""Issue 20, rows 3, 4, 12 and 13 (sweep, reproduction and timing stores): folders that say what
they are, studies that trust only verified runs, outputs checked before the work, hand-edited
stores refused by name.

Every refusal is one line on stderr, exit code 2, no traceback, and the folder refused is
byte-identical afterwards."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import pytest

from experiments.cli import main
from experiments.run import folder as runfolder

SPEC = """
[sweep]
base = "buttons_xcs"
seeds = 2
[fixed]
run.problems = 120
run.window = 10
[axes]
task.N = [200, 400]
"""
RUN_CELL = "task.N=200"


def refused(capsys, argv: list[str], *named: str) -> str:
    """``argv`` exits 2 with one line ``sgxcs: error: ...`` naming every text of ``named``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sgxcs: error: "), err
    for text in named:
        assert text in err, (text, err)
    return err


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (dot-files too) with its bytes."""
    files = sorted(p for p in root.rglob("*") if p.is_file())
    return {str(p.relative_to(root)): p.read_bytes() for p in files}


def unmark(root: Path) -> None:
    """What a folder of an older sgxcs looks like: no ``.sgxcs.json`` anywhere."""
    for p in root.rglob(runfolder.MARK):
        p.unlink()


def run_argv(out: Path, problems: int = 120) -> list[str]:
    return ["run", "buttons_xcs", "--out", str(out), "--quiet", "--set", f"run.problems={problems}"]


def sweep_argv(spec: Path, out: Path) -> list[str]:
    return ["sweep", str(spec), "--out", str(out), "--jobs", "1", "--quiet"]


def reproduce_argv(out: Path) -> list[str]:
    return ["reproduce", "--models", "xcs", "--runs", "2", "--problems", "120", "--window", "10",
            "--smooth", "10", "--jobs", "1", "--quiet", "--out", str(out)]  # fmt: skip


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """One folder of each kind: a run, a study (sweep), a reproduction, a teaching session."""
    tmp = tmp_path_factory.mktemp("folders")
    spec = tmp / "grid.toml"
    spec.write_text(SPEC)
    assert main(run_argv(tmp / "run")) == 0
    assert main(sweep_argv(spec, tmp / "sweep")) == 0
    assert main(reproduce_argv(tmp / "reproduction")) == 0
    session = tmp / "session"
    session.mkdir()
    (session / "session.json").write_text('{"format": "sgxcs.teach.session"}\n')
    (session / "trials.csv").write_text("problem,mode,steps,reward,optimal,macro,micro,signals\n")
    return {"spec": spec, "run": tmp / "run", "sweep": tmp / "sweep",
            "reproduction": tmp / "reproduction", "session": session}  # fmt: skip


def copy(made: dict[str, Path], kind: str, tmp_path: Path) -> Path:
    dst = tmp_path / kind
    shutil.copytree(made[kind], dst)
    return dst


# -- row 3: every writer claims its folder, and refuses another kind or owner -----------------


def test_row3_each_writer_marks_its_folder_with_its_kind_and_owner(made):
    assert runfolder.kind_of(made["run"]) == ("run", None)
    assert runfolder.kind_of(made["sweep"]) == ("study", None)
    assert runfolder.kind_of(made["reproduction"]) == ("reproduction", None)
    up = os.path.join("..", "..", "..")
    for root, run in ((made["sweep"], RUN_CELL), (made["reproduction"], "buttons_xcs")):
        assert (root / runfolder.MARK).is_file()
        for seed in (0, 1):
            folder = root / "runs" / run / f"seed{seed}"
            assert json.loads((folder / runfolder.MARK).read_text()) == {
                "kind": "run", "part_of": up}  # fmt: skip


CROSS = [
    # (command, target, what the refusal names)
    ("run", "sweep", "holds a study"),
    ("run", "reproduction", "holds a reproduction"),
    ("run", "session", "holds a teaching session"),
    ("run", "sweep_run", "belongs to the study"),
    ("run", "reproduction_run", "belongs to the reproduction"),
    ("sweep", "run", "holds a run"),
    ("sweep", "reproduction", "holds a reproduction"),
    ("sweep", "session", "holds a teaching session"),
    ("reproduce", "run", "holds a run"),
    ("reproduce", "sweep", "holds a study"),
    ("reproduce", "session", "holds a teaching session"),
    ("figures", "run", "holds a run"),
    ("figures", "session", "holds a teaching session"),
]


def _target(made: dict[str, Path], name: str) -> Path:
    if name == "sweep_run":
        return made["sweep"] / "runs" / RUN_CELL / "seed0"
    if name == "reproduction_run":
        return made["reproduction"] / "runs" / "buttons_xcs" / "seed0"
    return made[name]


@pytest.mark.parametrize("marked", [True, False], ids=["marked", "older-sgxcs"])
@pytest.mark.parametrize(("command", "target", "named"), CROSS)
def test_row3_a_writer_refuses_a_folder_of_another_kind_or_owner(
    made, tmp_path, capsys, command, target, named, marked
):
    for kind in ("run", "sweep", "reproduction", "session"):
        copy(made, kind, tmp_path)
    if not marked:
        for kind in ("run", "sweep", "reproduction"):
            unmark(tmp_path / kind)
    else:  # as sgxcs teach marks its folder
        mark = {"kind": "teaching session", "part_of": None}
        (tmp_path / "session" / runfolder.MARK).write_text(json.dumps(mark))
    here = {k: tmp_path / k for k in ("run", "sweep", "reproduction", "session")}
    folder = _target(here, target)
    before = {k: snapshot(p) for k, p in here.items()}
    argv = {
        "run": run_argv(folder),
        "sweep": sweep_argv(made["spec"], folder),
        "reproduce": reproduce_argv(folder),
        "figures": ["figures", str(folder)],
    }[command]
    refused(capsys, argv, str(folder), named)
    assert {k: snapshot(p) for k, p in here.items()} == before


def test_row3_a_folder_of_another_sgxcs_mark_is_refused_by_name(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / runfolder.MARK).write_text('{"kind": "notebook"}')
    refused(capsys, run_argv(out), str(out / runfolder.MARK), "not an sgxcs folder mark")
    assert sorted(p.name for p in out.iterdir()) == [runfolder.MARK]


def test_row3_older_folders_still_open_and_resume(made, tmp_path, capsys):
    """A completed sweep and reproduction without any mark: figures draws them, the same
    command resumes them (nothing redone) and marks them."""
    sweep, repro = copy(made, "sweep", tmp_path), copy(made, "reproduction", tmp_path)
    unmark(sweep)
    unmark(repro)
    trials = {k: snapshot(p) for k, p in (("s", sweep / "runs"), ("r", repro / "runs"))}
    assert main(["figures", str(sweep)]) == 0
    assert main(["figures", str(repro)]) == 0
    capsys.readouterr()
    assert main([*sweep_argv(made["spec"], sweep), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs_skipped"] == 4
    assert main([*reproduce_argv(repro), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs_skipped"] == 2
    for key, root in (("s", sweep), ("r", repro)):
        now = snapshot(root / "runs")
        assert all(now[name] == data for name, data in trials[key].items()
                   if name.endswith(("trials.csv", "summary.json")))  # fmt: skip
    assert runfolder.kind_of(sweep) == ("study", None)
    up = os.path.join("..", "..", "..")
    assert runfolder.kind_of(sweep / "runs" / RUN_CELL / "seed1")[1] == up


def test_row3_a_rerun_of_a_run_keeps_its_files(made, tmp_path, capsys):
    run = copy(made, "run", tmp_path)
    trials = (run / "trials.csv").read_bytes()
    assert main(run_argv(run)) == 0
    assert (run / "trials.csv").read_bytes() == trials


# -- row 4: a study trusts only verified runs, one rule with a reproduction -------------------


def _cut(path: Path, rows: int = 10) -> None:
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:-rows]))


@pytest.mark.parametrize("kind", ["sweep", "reproduction"])
def test_row4_figures_refuses_a_damaged_run_naming_the_file(made, tmp_path, capsys, kind):
    root = copy(made, kind, tmp_path)
    cell = RUN_CELL if kind == "sweep" else "buttons_xcs"
    trials = root / "runs" / cell / "seed1" / "trials.csv"
    _cut(trials)
    before = snapshot(root)
    refused(capsys, ["figures", str(root)], str(trials), "rows where", "not trusted")
    assert snapshot(root) == before


@pytest.mark.parametrize("kind", ["sweep", "reproduction"])
def test_row4_the_resume_redoes_a_damaged_run_saying_so(made, tmp_path, capsys, kind):
    root = copy(made, kind, tmp_path)
    cell = RUN_CELL if kind == "sweep" else "buttons_xcs"
    trials = root / "runs" / cell / "seed1" / "trials.csv"
    good = trials.read_bytes()
    _cut(trials)
    argv = sweep_argv(made["spec"], root) if kind == "sweep" else reproduce_argv(root)
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    said = [line for line in captured.err.splitlines() if "redoing the run" in line]
    assert len(said) == 1 and str(trials) in said[0], captured.err
    assert json.loads(captured.out)["runs_computed"] == 1
    assert trials.read_bytes() == good
    assert main(["figures", str(root)]) == 0


def test_row4_a_hand_edited_run_summary_is_not_trusted(made, tmp_path, capsys):
    root = copy(made, "sweep", tmp_path)
    path = root / "runs" / RUN_CELL / "seed0" / "summary.json"
    summary = json.loads(path.read_text())
    summary["wall_s"] = "fast"
    path.write_text(json.dumps(summary))
    refused(capsys, ["figures", str(root)], str(path), "wall_s='fast'")


# -- row 12: every output checked before the work ---------------------------------------------


def _no_work(*args, **kwargs):
    raise AssertionError("the work ran before the output was checked")


def test_row12_diagnose_out_checked_before_the_work(tmp_path, capsys, monkeypatch):
    import experiments.diagnose as diagnose

    monkeypatch.setattr(diagnose, "diagnose", _no_work)
    f = tmp_path / "afile"
    f.write_text("x")
    argv = ["diagnose", "buttons_sgxcs", "--set", "run.problems=20", "--quiet", "--out"]
    refused(capsys, argv + [str(f)], "--out", str(f), "is a file")
    refused(capsys, argv + [str(f / "sub")], "--out", str(f / "sub"), f"{f} is a file")
    refused(capsys, [*argv, str(tmp_path / "d"), "--seeds", "-1"], "--seeds -1")
    assert f.read_text() == "x" and not (tmp_path / "d").exists()


def test_row12_sweep_out_checked_before_the_work(made, tmp_path, capsys, monkeypatch):
    import experiments.study.engine as driver

    monkeypatch.setattr(driver, "run_sweep", _no_work)
    f = tmp_path / "afile"
    f.write_text("x")
    refused(capsys, sweep_argv(made["spec"], f), "--out", str(f), "is a file")
    refused(capsys, sweep_argv(made["spec"], f / "sub"), str(f / "sub"), f"{f} is a file")
    assert f.read_text() == "x"


def test_row12_the_shared_output_file_check(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(ValueError, match=r"--json .*folder: is a folder; expected a file"):
        runfolder.check_output_file(folder, "--json")
    with pytest.raises(ValueError, match=r"--markdown .*afile/x.md: .*afile is a file"):
        runfolder.check_output_file(f / "x.md", "--markdown")
    assert runfolder.check_output_file(tmp_path / "new" / "x.json", "--json")
    assert runfolder.check_output_file(f, "--json") == f  # an existing file is replaced
    assert not (tmp_path / "new").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_row12_an_unwritable_folder_is_refused_before_the_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(ValueError, match="not writable"):
        runfolder.check_output_file(ro / "x.json", "--json")
    with pytest.raises(ValueError, match="not writable"):
        runfolder.check_output_folder(ro / "out", "--out")


# -- row 13: hand-edited stores refused naming the file and the field -------------------------


def _edit(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


SWEEP_EDITS = {
    "cells a string": (lambda m: m.update(cells="x"), "cells='x'"),
    "cell not a table": (lambda m: m["cells"].__setitem__(0, 1), "cells[0]=1"),
    "cell key missing": (lambda m: m["cells"][0].pop("key"), "cells[0].key='<missing>'"),
    "cell key a path": (lambda m: m["cells"][0].update(key="../../x"), "cells[0].key="),
    "cell key twice": (lambda m: m["cells"][1].update(key=m["cells"][0]["key"]), "cells[1].key"),
    "cell values": (lambda m: m["cells"][0].update(values={}), "cells[0].values"),
    "problems": (
        lambda m: m["cells"][0]["config"]["run"].update(problems="big"),
        "cells[0].config.run.problems='big'",
    ),  # fmt: skip
    "window nan": (
        lambda m: m["cells"][0]["config"]["run"].update(window=math.nan),
        "cells[0].config.run.window=nan",
    ),  # fmt: skip
    "seeds negative": (lambda m: m.update(seeds=[-1]), "seeds=[-1]"),
    "seeds a string": (lambda m: m.update(seeds="abc"), "seeds='abc'"),
    "seeds empty": (lambda m: m.update(seeds=[]), "seeds=[]"),
    "seeds missing": (lambda m: m.pop("seeds"), "seeds='<missing>'"),
    "reference unknown": (lambda m: m.update(reference="nope"), "reference='nope'"),
    "reference a number": (lambda m: m.update(reference=3), "reference=3"),
    "reference table": (lambda m: m.update(reference={}), "reference.task.N=200='<missing>'"),
    "axes": (lambda m: m["spec"].update(axes=1), "spec.axes=1"),
    "axis values": (lambda m: m["spec"]["axes"].update({"task.N": [[1]]}), "spec.axes.task.N"),
    "spec missing": (lambda m: m.pop("spec"), "spec='<missing>'"),
    "spec name missing": (lambda m: m["spec"].pop("name"), "spec.name='<missing>'"),
    "label missing": (lambda m: m["cells"][1].pop("label"), "cells[1].label='<missing>'"),
    "a list": (lambda m: (m.clear(), m.update(format=[])), "not a sweep manifest"),
}


@pytest.mark.parametrize("edit", list(SWEEP_EDITS))
def test_row13_an_edited_sweep_json_is_refused_naming_the_field(made, tmp_path, capsys, edit):
    root = copy(made, "sweep", tmp_path)
    change, named = SWEEP_EDITS[edit]
    _edit(root / "sweep.json", change)
    before = snapshot(root)
    refused(capsys, ["figures", str(root)], str(root / "sweep.json"), named)
    assert snapshot(root) == before


TIMING_EDITS = {
    "an empty call": ('{"invocations": [{}]}', "invocations[0]."),
    "calls a string": ('{"invocations": "x"}', "invocations='x'"),
    "a list": ("[]", "expected a table"),
    "not json": ("{", "not valid JSON"),
    "wall nan": (None, "wall_s=nan"),
    "load one number": (None, "load_average=[1]"),
}


def _timing_edit(root: Path, edit: str) -> None:
    path = root / "timing.json"
    text = TIMING_EDITS[edit][0]
    if text is not None:
        path.write_text(text)
    elif edit == "wall nan":
        _edit(path, lambda t: t["invocations"][0].update(wall_s=math.nan))
    else:
        _edit(path, lambda t: t["invocations"][0].update(load_average=[1]))


@pytest.mark.parametrize("kind", ["sweep", "reproduction"])
@pytest.mark.parametrize("edit", list(TIMING_EDITS))
def test_row13_an_edited_timing_json_is_refused_naming_the_field(
    made, tmp_path, capsys, kind, edit
):
    root = copy(made, kind, tmp_path)
    _timing_edit(root, edit)
    before = snapshot(root)
    refused(capsys, ["figures", str(root)], str(root / "timing.json"), TIMING_EDITS[edit][1])
    assert snapshot(root) == before


def test_row13_a_resume_refuses_an_edited_timing_json_before_any_run(made, tmp_path, capsys):
    root = copy(made, "sweep", tmp_path)
    (root / "runs" / RUN_CELL / "seed0" / "summary.json").unlink()  # one run to redo
    _timing_edit(root, "an empty call")
    before = snapshot(root)
    refused(capsys, sweep_argv(made["spec"], root), str(root / "timing.json"))
    assert snapshot(root) == before


REPRODUCTION_EDITS = {
    "run table": (lambda m: m["models"][0]["config"].update(run=1), "models[0].config.run=1"),
    "seeds": (lambda m: m.update(seeds=[0.5]), "seeds=[0.5]"),
    "window nan": (lambda m: m.update(window=math.nan), "window=nan"),
}


@pytest.mark.parametrize("edit", list(REPRODUCTION_EDITS))
def test_row13_an_edited_reproduction_json_is_refused_naming_the_field(
    made, tmp_path, capsys, edit
):
    root = copy(made, "reproduction", tmp_path)
    change, named = REPRODUCTION_EDITS[edit]
    _edit(root / "reproduction.json", change)
    before = snapshot(root)
    refused(capsys, ["figures", str(root)], str(root / "reproduction.json"), named)
    assert snapshot(root) == before


def test_row13_an_edited_error_record_is_no_failure(made, tmp_path, capsys):
    """An ``error.json`` that is not a table is not a failure of this run: not done yet."""
    root = copy(made, "sweep", tmp_path)
    folder = root / "runs" / RUN_CELL / "seed0"
    runfolder.forget(folder)
    (folder / "error.json").write_text("[1, 2]")
    assert main(["figures", str(root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"]["missing"] == 1


# -- row 13, property: any one edit of a store, then `sgxcs figures` --------------------------

ODD = [None, "", "x", "../x", -1, 0, 1.5, 10**30, 1e308, math.nan, math.inf, True, [], {}, [1],
       {"a": 1}, [[]], "<missing>"]  # fmt: skip
STORES = {
    "sweep": ["sweep.json", "timing.json", f"runs/{RUN_CELL}/seed0/summary.json"],
    "reproduction": ["reproduction.json", "timing.json", "runs/buttons_xcs/seed1/summary.json"],
}


def _mutate(data, draw) -> object:
    """``data`` with one value somewhere in it replaced by an odd one, or a key removed."""
    if not isinstance(data, dict | list) or not data or draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(ODD))
    keys = list(data) if isinstance(data, dict) else list(range(len(data)))
    key = keys[draw(st.integers(0, len(keys) - 1))]
    if isinstance(data, dict) and draw(st.integers(0, 4)) == 0:
        del data[key]
        return data
    data[key] = _mutate(data[key], draw)
    return data


try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover - hypothesis is a dev dependency
    st = None

if st is not None:

    @settings(
        max_examples=int(os.environ.get("SGXCS_PROPERTY_EXAMPLES", "25")),
        deadline=None,
        derandomize="SGXCS_PROPERTY_EXAMPLES" not in os.environ,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )
    @given(kind=st.sampled_from(sorted(STORES)), data=st.data())
    def test_row13_any_edit_of_a_store_ends_in_exit_0_or_one_line(made, tmp_path_factory,
                                                                  capsys, kind, data):  # fmt: skip
        root = tmp_path_factory.mktemp("edit") / kind
        shutil.copytree(made[kind], root)
        name = data.draw(st.sampled_from(STORES[kind]))
        path = root / name
        edited = _mutate(json.loads(path.read_text()), data.draw)
        path.write_text(json.dumps(edited))
        before = snapshot(root)
        capsys.readouterr()
        code = main(["figures", str(root)])  # any other exception fails the test: a traceback
        err = capsys.readouterr().err
        assert code in (0, 2), err
        if code == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("sgxcs: error: "), err
            assert snapshot(root) == before, f"a refused figures wrote files: {err}"
        shutil.rmtree(root.parent)
