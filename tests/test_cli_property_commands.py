"""Issue 20, property: the commands beyond ``sgxcs run`` (``sweep``, ``figures``, ``diagnose``,
``teach``), thrown random inputs through the CLI, end in exit 0 or exit 2 (one line naming what
is wrong), never a traceback, never a hang, never a file under a final name from a failed
command, and never a change to a folder they refuse.

The inputs: spec files written from random lines, random options, ``--out`` a fresh folder, a
file, or a copy of a folder of each kind (a run, a study, a reproduction, a teaching session),
and copies of those folders with one file damaged (deleted, cut short, garbage, or one JSON
field set to a hostile value). Each command line runs in a forked child of one warm process
(``cli_sandbox.py``) under a time limit; ``sgxcs teach`` gets Ctrl-C once it prints its page's
address. A bounded number of examples, the same every time (``SGXCS_PROPERTY_EXAMPLES`` and
``--hypothesis-seed`` for a longer, random search).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from cli_sandbox import Sandbox
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.run import folder as runfolder

EXAMPLES = int(os.environ.get("SGXCS_PROPERTY_EXAMPLES", "12"))
SEARCH = "SGXCS_PROPERTY_EXAMPLES" in os.environ
TIMEOUT_S = 300.0  # a hang; a legitimate example takes a few seconds on an idle machine
KINDS = ("run", "study", "reproduction", "teaching session")
#: Names that only a command that succeeded may leave under --out.
FINAL = ("trials.csv", "summary.json", "report.md", "sweep.json", "reproduction.json",
         "session.json", "diagnosis.md", "task_model.json")  # fmt: skip
PROPERTY = settings(
    max_examples=EXAMPLES,
    deadline=None,  # the sandbox's time limit stands in for it, and kills a hang
    derandomize=not SEARCH,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module")
def sandbox():
    box = Sandbox(TIMEOUT_S)
    yield box
    box.close()


def _ok(box: Sandbox, argv: list[str], folder: Path, interrupt_on: str | None = None) -> None:
    r = box.run(argv, folder, interrupt_on)
    assert r["rc"] in ((0, 130) if interrupt_on else (0,)), (argv, r)


SPEC = """[sweep]
base = "mux6"
seeds = 1
[axes]
task.N = [100, 200]
"""


@pytest.fixture(scope="module")
def folders(sandbox, tmp_path_factory):
    """A small folder of each kind, made once by the CLI; examples work on copies."""
    base = tmp_path_factory.mktemp("kinds")
    (base / "spec.toml").write_text(SPEC)
    _ok(sandbox, ["run", "mux6", "--quiet", "--set", "run.problems=20", "--out",
                  str(base / "run")], base)  # fmt: skip
    _ok(sandbox, ["sweep", str(base / "spec.toml"), "--quiet", "--jobs", "1", "--set",
                  "run.problems=20", "--out", str(base / "study")], base)  # fmt: skip
    _ok(sandbox, ["reproduce", "--models", "xcs", "--runs", "1", "--problems", "20", "--jobs",
                  "1", "--quiet", "--out", str(base / "reproduction")], base)  # fmt: skip
    _ok(sandbox, ["teach", "--no-browser", "--set", "run.problems=4", "--out",
                  str(base / "teaching session")], base, interrupt_on="Teaching page:")  # fmt: skip
    made = {kind: base / kind for kind in KINDS}
    for kind, folder in made.items():
        assert runfolder.kind_of(folder)[0] == kind, folder
    return made


# -- damage ----------------------------------------------------------------------------------

HOSTILE = [None, "x", -1, 0, 10**30, 2**63, 1e308, -1e308, math.nan, [], {}, [[[[[]]]]], True]


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.name != runfolder.LOCK)


def _fields(obj, path=()):
    """Every path into a JSON value (dict keys, list indices)."""
    yield path
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _fields(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield from _fields(v, (*path, i))


def _set(obj, path, value):
    if not path:
        return value
    obj[path[0]] = _set(obj[path[0]], path[1:], value)
    return obj


def damage(folder: Path, draw) -> str:
    """Damage one file of ``folder`` as ``draw`` (hypothesis' data) chooses; what was done."""
    files = _files(folder)
    target = draw(st.sampled_from(files))
    how = draw(st.sampled_from(["delete", "cut", "garbage", "field", "field"]))
    if how == "field" and target.suffix != ".json":
        how = "cut"
    if how == "delete":
        target.unlink()
    elif how == "cut":
        data = target.read_bytes()
        target.write_bytes(data[: draw(st.integers(0, max(len(data) - 1, 0)))])
    elif how == "garbage":
        target.write_bytes(draw(st.sampled_from([b"", b"{", b"\xff\xfe", b"[1, 2]\n", b"null"])))
    else:
        obj = json.loads(target.read_text())
        path = draw(st.sampled_from(list(_fields(obj))))
        value = draw(st.sampled_from(HOSTILE))
        target.write_text(json.dumps(_set(obj, path, value)))
    return f"{how} {target.relative_to(folder.parent)}"


def snapshot(folder: Path) -> dict[str, str]:
    if not folder.is_dir():
        return {}
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in _files(folder)}  # fmt: skip


def target(draw, folders: dict[str, Path], tmp: Path, damaged: bool = False) -> tuple[Path, str]:
    """An --out / DIR: a fresh folder, a file, or a copy of a folder of some kind (damaged, if
    ``damaged`` and hypothesis says so)."""
    what = draw(st.sampled_from(["fresh", "file", *KINDS]))
    if what == "fresh":
        return tmp / "out", what
    if what == "file":
        (tmp / "out").write_text("not a folder\n")
        return tmp / "out", what
    out = tmp / "out"
    shutil.copytree(folders[what], out)
    if damaged and draw(st.booleans()):
        what += ": " + damage(out, draw)
    return out, what


def check(r: dict, argv: list[str], out: Path, before: dict[str, str], what: str) -> None:
    """The invariants of every command line: no hang, no traceback, exit 0 or 2; a refusal is
    one line and leaves ``out`` as it was (nothing under a final name in a new folder)."""
    shown = f"sgxcs {' '.join(argv)}\n(--out: {what})\nrc={r['rc']}\nstderr:\n{r['stderr']}"
    assert not r["timed_out"], f"hang (killed after {TIMEOUT_S} s): {shown}"
    assert "Traceback" not in r["stderr"], shown
    if r.get("interrupted"):
        assert r["rc"] in (0, 130), shown
        return
    assert r["rc"] in (0, 2), shown
    if r["rc"] == 2:
        lines = r["stderr"].strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("sgxcs: error: "), shown
        if before:
            assert snapshot(out) == before, f"a refused command changed {out}: {shown}"
        elif out.is_dir():
            left = [n for n in FINAL if list(out.rglob(n))]
            assert not left, f"a refused command left {left}: {shown}"


# -- sweep -----------------------------------------------------------------------------------

SPEC_LINES = st.sampled_from([
    "[sweep]", 'base = "mux6"', 'base = "buttons_xcs"', 'base = "nope"', "seeds = 1",
    "seeds = 0", "seeds = [1, 2]", "seeds = -1", 'seeds = "x"', "reference = { task.N = 100 }",
    "reference = { task.N = 7 }", "[axes]", "task.N = [100, 200]", "task.N = [100, 100.0]",
    "task.N = []", 'task.N = "x"', "task.bogus = [1]", "teacher.engagement = [1, 1.0]",
    "env.n_bits = [1, 2]", "garbage =", "[bogus]", "x = 1",
])  # fmt: skip


@PROPERTY
@given(data=st.data(), lines=st.lists(SPEC_LINES, max_size=10),
       seeds=st.sampled_from([None, "1", "0", "-1"]),
       extra=st.lists(st.sampled_from(["task.N=abc", "bogus", "run.window=0", "task.N=150"]),
                      max_size=2),
       jobs=st.sampled_from(["1", "-1"]))  # fmt: skip
def test_sweep(sandbox, folders, data, lines, seeds, extra, jobs):
    with tempfile.TemporaryDirectory(prefix="sgxcs-prop-") as name:
        tmp = Path(name)
        spec = tmp / "spec.toml"
        spec.write_text("\n".join(lines) + "\n")
        out, what = target(data.draw, folders, tmp)
        argv = ["sweep", str(spec), "--quiet", "--jobs", jobs, "--set", "run.problems=20",
                "--out", str(out)]  # fmt: skip
        argv += ["--seeds", seeds] if seeds else []
        for e in extra:
            argv += ["--set", e]
        before = snapshot(out)
        r = sandbox.run(argv, tmp)
        check(r, argv, out, before, what)
        if r["rc"] == 0:
            assert runfolder.kind_of(out)[0] == "study"
            assert (out / "report.md").is_file() and (out / "summary.json").is_file()


# -- figures ---------------------------------------------------------------------------------


@PROPERTY
@given(data=st.data(), window=st.sampled_from([None, "0", "5", "-1"]),
       smooth=st.sampled_from([None, "1", "0"]))  # fmt: skip
def test_figures(sandbox, folders, data, window, smooth):
    with tempfile.TemporaryDirectory(prefix="sgxcs-prop-") as name:
        tmp = Path(name)
        out, what = target(data.draw, folders, tmp, damaged=True)
        argv = ["figures", str(out)]
        argv += ["--window", window] if window else []
        argv += ["--smooth", smooth] if smooth else []
        before = snapshot(out)
        r = sandbox.run(argv, tmp)
        check(r, argv, out, before, what)
        # a run whose recorded files were damaged is never trusted by a study's tables
        if r["rc"] == 0 and ": " in what:
            how, path = what.split(": ", 1)[1].split(" ", 1)
            name = Path(path).name
            recorded = name == "trials.csv" or name.endswith("_model.json")
            if "/runs/" in f"/{path}" and recorded and how != "field":
                pytest.fail(f"figures accepted a damaged run ({what}): {r['stderr']}")


# -- diagnose --------------------------------------------------------------------------------


@PROPERTY
@given(data=st.data(),
       config=st.sampled_from(["buttons_sgxcs_terminal", "buttons_xcs", "mux6", "nope"]),
       seeds=st.sampled_from([["0"], ["0", "1"], ["-1"]]),
       every=st.sampled_from(["1", "5", "0", "-1"]),
       extra=st.lists(st.sampled_from(["task.N=abc", "bogus", "env.n_buttons=3",
                                       "teacher.kind=\"none\""]), max_size=2))  # fmt: skip
def test_diagnose(sandbox, folders, data, config, seeds, every, extra):
    with tempfile.TemporaryDirectory(prefix="sgxcs-prop-") as name:
        tmp = Path(name)
        out, what = target(data.draw, folders, tmp)
        argv = ["diagnose", config, "--quiet", "--seeds", *seeds, "--every", every,
                "--set", "run.problems=20", "--out", str(out)]  # fmt: skip
        for e in extra:
            argv += ["--set", e]
        before = snapshot(out)
        r = sandbox.run(argv, tmp)
        check(r, argv, out, before, what)
        if r["rc"] == 0:
            assert (out / "diagnosis.md").is_file()


# -- teach -----------------------------------------------------------------------------------


@PROPERTY
@given(data=st.data(),
       config=st.sampled_from([None, "buttons_sgxcs", "buttons_sgxcs_terminal", "mux6", "nope"]),
       seed=st.sampled_from([None, "0", "-1"]),
       extra=st.lists(st.sampled_from(["task.N=abc", "task.N=\"big\"", "bogus",
                                       "env.n_buttons=100000", "env.n_buttons=3",
                                       "agent.bootstrap_actions=\"bogus\"", "run.problems=0",
                                       "teacher.engagement=nan"]), max_size=2),
       port=st.sampled_from([None, "-1", "70000"]),
       delay=st.sampled_from([None, "0.5", "-1", "nan"]))  # fmt: skip
def test_teach(sandbox, folders, data, config, seed, extra, port, delay):
    with tempfile.TemporaryDirectory(prefix="sgxcs-prop-") as name:
        tmp = Path(name)
        out, what = target(data.draw, folders, tmp, damaged=True)
        argv = ["teach", *([config] if config else []), "--no-browser", "--set",
                "run.problems=4", "--out", str(out)]  # fmt: skip
        argv += ["--seed", seed] if seed else []
        argv += ["--port", port] if port else []
        argv += ["--delay", delay] if delay else []
        for e in extra:
            argv += ["--set", e]
        before = snapshot(out)
        r = sandbox.run(argv, tmp, interrupt_on="Teaching page:")
        check(r, argv, out, before, what)
        if r["interrupted"]:
            assert runfolder.kind_of(out)[0] == "teaching session", what
        elif r["rc"] == 2 and not before:
            assert not out.exists() or out.is_file(), f"a refused teach left {out}"
