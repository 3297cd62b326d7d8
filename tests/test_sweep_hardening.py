"""Issue 20, the study engine's inputs and backends: a Ray address where nothing listens is
refused at once (row 5); a huge grid is refused by its size before any cell is built (row 6);
equal axis values and cells of the same resolved config are refused, a long cell key is
shortened, child processes and temporary folders are cleaned on every exit, and a malformed
``--set`` shows the expected form (row 15).

No test here depends on timing: the processes started are polled for, with deadlines far past
the expected seconds (the CI machine is busy)."""

from __future__ import annotations

import importlib.util
import itertools
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from procs import process_stats

from experiments.api import run_study
from experiments.cli import main
from experiments.run import config as cfg
from experiments.study import compute
from experiments.study import ray as ray_backend
from experiments.study import spec as spec_mod
from experiments.study.backends import INTERRUPTED, LocalBackend, Task
from experiments.study.grid import matches
from experiments.study.ray import RayBackend
from experiments.study.spec import KEY_MAX, MAX_RUNS, cell_key, grid_size, parse_spec

REPO = Path(__file__).resolve().parents[1]
BASE = {"sweep": {"base": "buttons_sgxcs_qvalue", "seeds": 1}}
TINY = {"run": {"problems": 40, "window": 5}}
#: Far past what each step takes on an idle machine (a second or two; Ray's start ~10 s).
DEADLINE_S = 120.0


def spec(axes: dict, **tables) -> spec_mod.Spec:
    return parse_spec({**BASE, "axes": axes, **tables}, "test.toml")


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("sgxcs: error: ") and err.count("\n") == 1, err
    return err


def free_port() -> int:
    """A port where nothing listens: bound to get it, then closed."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_spec(path: Path, body: str) -> Path:
    path.write_text('[sweep]\nbase = "buttons_sgxcs_qvalue"\nseeds = 1\n' + body)
    return path


# -- --set (row 15) ---------------------------------------------------------------------------


@pytest.mark.parametrize("item", ["bogus", "", "=1", ".N=1", "task.=1", "task.N", "a.b.c=1"])
def test_a_malformed_set_shows_the_expected_form(item):
    with pytest.raises(ValueError) as e:
        cfg.parse_override(item)
    assert "expected section.key=value" in str(e.value) and repr(item) in str(e.value)


def test_set_without_a_value_or_of_an_unknown_section_is_refused_by_name():
    with pytest.raises(ValueError, match="no value after '='; expected section.key=value"):
        cfg.parse_override("task.N=")
    with pytest.raises(ValueError, match="unknown section 'bogus'"):
        cfg.parse_override("bogus.x=1")
    assert cfg.parse_override(" task.N = 800 ") == ("task", "N", 800)


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "engagement_consistency"],
        ["reproduce", "--runs", "1", "--problems", "10"],
        ["run", "buttons_xcs"],
    ],
)
def test_every_command_refuses_set_bogus_showing_the_form(argv, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out), "--set", "bogus"]) == 2
    err = one_line_error(capsys)
    assert "--set 'bogus': expected section.key=value" in err
    assert not out.exists()


def test_a_bare_ctrl_c_says_interrupted_not_an_empty_line(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr("experiments.commands.study._cmd_sweep", interrupted)
    assert main(["sweep", "engagement_consistency"]) == 130
    assert capsys.readouterr().err == "sgxcs: interrupted\n"


# -- the grid's size (row 6) ------------------------------------------------------------------


def huge_axes(n: int = 30) -> dict:
    values = [round(0.01 * (i + 1), 2) for i in range(n)]
    return {
        "teacher": {"engagement": values, "consistency": values},
        "task": {"beta": values, "nu": [float(i + 1) for i in range(n)]},
    }


def test_a_huge_grid_is_refused_by_its_size_before_any_cell_is_built(monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("a cell was built")

    monkeypatch.setattr(spec_mod, "model_cell", no_build)
    with pytest.raises(ValueError) as e:
        spec(huge_axes())
    text = str(e.value)
    assert "810,000 cells x 1 seed = 810,000 runs" in text
    assert f"--max-runs {MAX_RUNS:,}" in text and "--max-runs 810000" in text


def test_max_runs_lifts_the_cap_and_the_exclusions_count():
    axes = {"teacher": {"engagement": [1, 0.3, 0.1], "consistency": [1, 0.9]}}
    data = {**BASE, "sweep": {**BASE["sweep"], "seeds": 2}, "axes": axes}
    with pytest.raises(ValueError, match="6 cells x 2 seeds = 12 runs, more than --max-runs 11"):
        parse_spec(data, "t.toml", max_runs=11)
    assert len(parse_spec(data, "t.toml", max_runs=12).cells) == 6
    excluded = {**data, "exclude": [{"teacher": {"engagement": 0.1}}]}  # 4 cells x 2 seeds
    assert len(parse_spec(excluded, "t.toml", max_runs=8).cells) == 4
    with pytest.raises(ValueError, match="--max-runs 0: expected a positive number"):
        parse_spec(data, "t.toml", max_runs=0)


def test_the_grid_size_is_exact_with_overlapping_exclusions():
    axes = {"a.x": [0, 1, 2, 3], "a.y": [0, 1, 2], "a.z": ["p", "q"]}
    exclusions = [
        {"a.x": [0, 1]},
        {"a.x": [1, 2], "a.y": [0]},
        {"a.y": [0, 2], "a.z": ["q"]},
        {"a.z": ["p"], "a.x": [3]},
    ]
    names = list(axes)
    for k in range(len(exclusions) + 1):
        for chosen in itertools.combinations(exclusions, k):
            combos = [dict(zip(names, c)) for c in itertools.product(*axes.values())]
            want = sum(not any(matches(v, e) for e in chosen) for v in combos)
            assert grid_size(axes, list(chosen)) == (want, True)


def test_the_sweep_command_refuses_a_huge_grid_and_writes_nothing(tmp_path, capsys):
    lines = [f"{k} = {v}" for k, v in spec_mod._flatten(huge_axes(), "axes").items()]
    path = write_spec(tmp_path / "huge.toml", "[axes]\n" + "\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert "810,000 runs, more than --max-runs 10,000" in one_line_error(capsys)
    assert main(["sweep", str(path), "--out", str(out), "--max-runs", "-1"]) == 2
    assert "--max-runs -1: expected a positive number" in one_line_error(capsys)
    assert not out.exists()


# -- equal cells (row 15) ---------------------------------------------------------------------


def test_equal_axis_values_are_refused_naming_them():
    with pytest.raises(
        ValueError, match=r"axes.teacher.engagement lists a value twice \(1 and 1.0"
    ):
        spec({"teacher": {"engagement": [1, 1.0]}})


def test_cells_of_the_same_resolved_config_are_refused_naming_them():
    with pytest.raises(ValueError) as e:
        spec({"run": {"exploit_learning": [True, "full"]}})
    assert "'run.exploit_learning=true' and 'run.exploit_learning=full'" in str(e.value)
    assert "resolve to the same config" in str(e.value)


# -- long cell keys (row 15) ------------------------------------------------------------------


LONG_AXES = {
    "teacher": {"engagement": [1, 0.5], "consistency": [0.99999999999]},
    "task": {
        k: [v]
        for k, v in [
            ("theta_ga", 12),
            ("theta_del", 20),
            ("theta_sub", 20),
            ("epsilon0", 10.0),
            ("alpha", 0.1),
            ("beta", 0.2),
            ("chi", 0.8),
            ("mu", 0.04),
        ]
    },  # fmt: skip
    "social": {k: [v] for k, v in [("theta_ga", 12), ("theta_del", 20), ("theta_sub", 20)]},
}


def test_a_long_cell_key_is_shortened_the_same_way_every_time():
    values = {f"teacher.k{i}": "v" * 20 for i in range(12)}
    key = cell_key(values)
    assert len(key) == KEY_MAX and key == cell_key(dict(values))
    assert key.startswith("teacher.k0=" + "v" * 20) and key[-13] == "+"
    other = cell_key({**values, "teacher.k11": "v" * 19 + "w"})  # differs only past the cut
    assert other != key and other[:-13] == key[:-13]
    short = {"teacher.engagement": 1}
    assert cell_key(short) == "teacher.engagement=1"


def test_a_sweep_whose_cell_keys_are_too_long_for_a_file_name_runs(tmp_path):
    s = parse_spec({**BASE, "fixed": TINY, "axes": LONG_AXES}, "long.toml")
    full = ",".join(f"{a}={v}" for a, v in s.cells[0].values.items())
    assert len(full) > KEY_MAX and all(len(c.key) <= KEY_MAX for c in s.cells)
    result = run_study(s, tmp_path / "out", LocalBackend(1), progress=False)
    assert result["timing"]["runs_computed"] == 2 and result["timing"]["runs_failed"] == 0
    for c in s.cells:
        assert (tmp_path / "out" / "runs" / c.key / "seed0" / "trials.csv").is_file()
        assert (tmp_path / "out" / "configs" / f"{c.key}.toml").is_file()


# -- temporary folders (row 15) ---------------------------------------------------------------

HOLD = """
import sys, time
sys.path.insert(0, {repo!r})
from experiments.study.compute import scratch
with scratch() as path:
    print(path, flush=True)
    time.sleep(3600)
"""


def test_the_folder_of_a_killed_run_is_removed_by_the_next_and_a_live_one_kept(tmp_path):
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    code = HOLD.format(repo=str(REPO))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                              env=env) for _ in range(2)]  # fmt: skip
    try:
        held = [Path(p.stdout.readline().strip()) for p in procs]
        assert all(h.is_dir() and h.parent == tmp_path for h in held)
        procs[0].kill()
        procs[0].wait()
        unmarked = tmp_path / f"{compute.SCRATCH_PREFIX}unmarked"  # not taken yet: left alone
        unmarked.mkdir()
        assert compute.reap(tmp_path) == [held[0]]
        assert not held[0].exists() and held[1].is_dir() and unmarked.is_dir()
    finally:
        for p in procs:
            p.kill()
            p.wait()
            p.stdout.close()
    assert compute.reap(tmp_path) == [held[1]]


def test_a_run_leaves_no_temporary_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr("tempfile.tempdir", None)
    result = compute.compute(cfg.load("buttons_xcs", ["run.problems=20", "run.window=5"]), 0)
    assert "trials.csv" in result["files"] and compute._OWNED not in result["files"]
    assert list(tmp_path.iterdir()) == []


def killed_in_its_run_once(config, seed):
    """A worker killed (SIGKILL) in the middle of its first run, inside the run's folder."""
    marker = Path(os.environ["SGXCS_TEST_MARKER"])
    with compute.scratch() as path:
        (path / "trials.csv.partial").write_text("problem\n")
        if not marker.exists():
            marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
    return {"ok": True, "files": {"seed": str(seed).encode()}, "wall_s": 0.0}


def test_the_folder_of_a_killed_worker_is_removed_by_its_retry(tmp_path, monkeypatch):
    (tmp_path / "tmp").mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))  # the workers' temp folder
    monkeypatch.setenv("SGXCS_TEST_MARKER", str(tmp_path / "killed"))
    results = []
    backend = LocalBackend(1, retries=1, work=killed_in_its_run_once)
    backend.run([Task("k", {}, 0)], lambda t, out: results.append(out))
    assert (tmp_path / "killed").exists() and results[0]["ok"] and results[0]["attempts"] == 2
    assert scratch_folders(tmp_path) == []


# -- processes on every exit (row 15) ---------------------------------------------------------


def descendants(pid: int) -> dict[int, str]:
    """pid -> start time of every process below ``pid`` (Linux /proc)."""
    parents = {p: (int(f[1]), f[19]) for p, f in process_stats().items()}
    found, todo = {}, [pid]
    while todo:
        p = todo.pop()
        for child, (parent, start) in parents.items():
            if parent == p and child not in found:
                found[child] = start
                todo.append(child)
    return found


def running(pid: int, start: str) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    fields = stat[stat.rfind(")") + 2 :].split()
    return fields[0] != "Z" and fields[19] == start


def poll(condition, what: str, seconds: float = DEADLINE_S) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def start_sweep(tmp_path: Path, *options: str) -> subprocess.Popen:
    """``sgxcs sweep`` of two long runs in a session of its own, its temp folder ``tmp/``."""
    path = write_spec(tmp_path / "long.toml", "[fixed]\nrun.problems = 100000000\n"
                      "[axes]\nteacher.engagement = [1, 0.3]\n")  # fmt: skip
    (tmp_path / "tmp").mkdir()
    # Ray's own folder stays where it was (its socket paths must be short)
    ray_tmp = os.environ.get("RAY_TMPDIR", os.environ.get("TMPDIR", "/tmp"))
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp"), "RAY_TMPDIR": ray_tmp}
    argv = [sys.executable, "-m", "experiments", "sweep", str(path), "--out",
            str(tmp_path / "out"), "--quiet", *options]  # fmt: skip
    return subprocess.Popen(argv, cwd=REPO, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip


def scratch_folders(tmp_path: Path) -> list[Path]:
    return list((tmp_path / "tmp").glob(f"{compute.SCRATCH_PREFIX}*"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_of_a_local_sweep_stops_its_workers_and_leaves_no_temporary_folder(tmp_path):
    proc = start_sweep(tmp_path, "--jobs", "2")
    try:
        poll(lambda: len(scratch_folders(tmp_path)) == 2 or proc.poll() is not None,
             "the runs did not start")  # fmt: skip
        assert proc.poll() is None, proc.stderr.read()
        children = descendants(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole group
        assert proc.wait(timeout=DEADLINE_S) == 130
        assert proc.stderr.read().decode() == f"sgxcs: {INTERRUPTED}\n"
        assert scratch_folders(tmp_path) == []
        poll(lambda: not any(running(p, s) for p, s in children.items()), "a worker lives on")
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()


#: In CI (``CI`` set) Ray must be installed (the Makefile installs the ``ray`` extra).
needs_ray = pytest.mark.skipif(
    importlib.util.find_spec("ray") is None and not os.environ.get("CI"), reason="needs Ray"
)


@needs_ray
def test_a_ray_address_where_nothing_listens_is_refused_at_once(tmp_path):
    path = write_spec(tmp_path / "s.toml", "[axes]\nteacher.engagement = [1]\n")
    address = f"127.0.0.1:{free_port()}"
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "experiments", "sweep", str(path), "--backend", "ray",
            "--address", address, "--out", str(out)]  # fmt: skip
    done = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=DEADLINE_S)
    assert done.returncode == 2, done.stderr
    assert (
        done.stderr.startswith(f"sgxcs: error: --address {address}")
        and done.stderr.count("\n") == 1
    ), done.stderr
    assert "no Ray cluster answers there" in done.stderr and "ray start --head" in done.stderr
    assert not out.exists()


class NoCluster:
    """Ray, as far as ``RayBackend._connect`` sees it, joining a port that is no Ray cluster."""

    def __init__(self) -> None:
        self.tries: list[str | None] = []

    def is_initialized(self) -> bool:
        return False

    def init(self, address: str, **options) -> None:
        self.tries.append(os.environ.get(ray_backend._GCS_TRIES_VAR))
        raise ConnectionError(f"Failed to connect to Ray cluster at {address}\nmore text")


@needs_ray
def test_a_port_that_is_no_ray_cluster_is_tried_once_and_refused_in_one_line(monkeypatch):
    monkeypatch.delenv(ray_backend._GCS_TRIES_VAR, raising=False)
    with socket.socket() as listening:  # something answers there, but not Ray
        listening.bind(("0.0.0.0", 0))
        listening.listen()
        address = f"127.0.0.1:{listening.getsockname()[1]}"
        backend = RayBackend(address)  # the address answers: accepted
        fake = NoCluster()
        with pytest.raises(ValueError) as e:
            backend._connect(fake)
        assert str(e.value).startswith(f"--address {address}: cannot join a Ray cluster there")
        assert "\n" not in str(e.value)
        assert fake.tries == [str(ray_backend.GCS_TRIES)]
        assert ray_backend._GCS_TRIES_VAR not in os.environ  # only while joining
        monkeypatch.setenv(ray_backend._GCS_TRIES_VAR, "7")  # the user's own: left as it is
        with pytest.raises(ValueError):
            backend._connect(fake)
        assert fake.tries[-1] == "7"


@needs_ray
def test_a_ray_backend_refuses_an_address_that_is_none():
    with pytest.raises(ValueError, match="--address garbage: expected HOST:PORT"):
        RayBackend("garbage")


@needs_ray
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_sigkilled_ray_sweep_leaves_no_ray_process_and_no_temporary_folder(tmp_path):
    proc = start_sweep(tmp_path, "--backend", "ray", "--jobs", "1")
    try:
        poll(lambda: scratch_folders(tmp_path) or proc.poll() is not None, "no run started")
        assert proc.poll() is None, proc.stderr.read()
        ray_processes = descendants(proc.pid)
        assert len(ray_processes) >= 3  # GCS, raylet, agents, a worker, the watchdog
        proc.kill()
        proc.wait()
        # Without the watchdog, Ray's agents outlive the driver by a minute or more.
        poll(lambda: not any(running(p, s) for p, s in ray_processes.items()),
             "a process of the sweep's Ray instance lives on")  # fmt: skip
        poll(lambda: not scratch_folders(tmp_path), "a temporary folder was left")
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()


def test_a_run_folder_has_its_mark_from_its_first_moment_and_a_stale_staging_one_is_reaped(
    tmp_path, monkeypatch
):
    """A worker killed at any moment leaves no folder ``reap`` cannot recognise: the folder is
    made under a staging name, locked and marked, then renamed; a staging folder left by a kill
    before the rename is removed once it is ``STAGING_STALE_S`` old and its lock is free."""
    monkeypatch.setattr(compute.tempfile, "tempdir", str(tmp_path))
    with compute.scratch() as path:
        assert path.name.startswith(compute.SCRATCH_PREFIX)
        assert (path / compute._OWNED).is_file()
        assert compute.reap(tmp_path) == []  # its lock is held: in use
    fresh = tmp_path / f"{compute._STAGING_PREFIX}fresh"
    old = tmp_path / f"{compute._STAGING_PREFIX}old"
    for d in (fresh, old):
        d.mkdir()
    past = time.time() - compute.STAGING_STALE_S - 5
    os.utime(old, (past, past))
    assert compute.reap(tmp_path) == [old]
    assert fresh.is_dir() and not old.exists()
