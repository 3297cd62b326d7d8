"""The Ray backend of `sgxcs sweep` on a local Ray instance (2 CPUs) against the local backend:
the same small grid gives byte-identical trials.csv files. In CI (``CI`` set) Ray must be
installed (the Makefile installs the ``ray`` extra); elsewhere the test is skipped without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from experiments.api import run_study
from experiments.study.backends import LocalBackend
from experiments.study.ray import RayBackend
from experiments.study.spec import parse_spec

if os.environ.get("CI"):
    import ray
else:
    ray = pytest.importorskip("ray")

GRID = {
    "sweep": {"base": "buttons_sgxcs_qvalue", "seeds": 2},
    "fixed": {"run": {"problems": 300, "window": 20}},
    "axes": {"teacher": {"engagement": [1, 0.3]}},
}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def trials(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.glob("runs/*/*/trials.csv")}


def test_ray_and_local_backends_give_byte_identical_trials(local_ray, tmp_path):
    spec = parse_spec(GRID, "grid.toml")
    by_ray = run_study(spec, tmp_path / "ray", RayBackend(retries=1), progress=False)
    by_local = run_study(spec, tmp_path / "local", LocalBackend(2), progress=False)
    assert by_ray["timing"]["runs_computed"] == by_local["timing"]["runs_computed"] == 4
    assert by_ray["timing"]["backend"]["backend"] == "ray"
    assert by_ray["timing"]["backend"]["cpus"] == 2
    got, want = trials(tmp_path / "ray"), trials(tmp_path / "local")
    assert len(got) == 4 and got == want
    for name in ("table.csv", "cells.csv"):  # same runs, same tables but for the wall times
        a = (tmp_path / "ray" / name).read_text().splitlines()
        b = (tmp_path / "local" / name).read_text().splitlines()
        assert [r.split(",")[:9] for r in a] == [r.split(",")[:9] for r in b]
    assert ray.is_initialized()  # a Ray the caller started is left running


def test_a_ray_task_whose_worker_dies_is_retried(local_ray, tmp_path):
    marker = tmp_path / "died"

    def die_once(config, seed):  # a nested function: Ray ships it by value
        if not marker.exists():
            marker.touch()
            os._exit(3)
        return {"ok": True, "files": {"x": b"1"}, "wall_s": 0.0}

    from experiments.study.backends import Task

    results = []
    RayBackend(retries=1, work=die_once).run([Task("k", {}, 0)], lambda t, o: results.append(o))
    assert marker.exists() and len(results) == 1 and results[0]["ok"]
