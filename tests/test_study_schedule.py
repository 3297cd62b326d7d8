"""The study engine's order and start: runs go out longest expected first (issue 16), which
changes nothing in their files; the local backend's workers start before the study is prepared,
and none outlives a study that is refused or has nothing to compute."""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import pytest
from procs import children

from experiments.api import page_of, run_study
from experiments.paper import results
from experiments.paper.reproduce import run_paper
from experiments.run.config import load
from experiments.study import schedule
from experiments.study.backends import InProcessBackend, LocalBackend, Task
from experiments.study.engine import run_sweep
from experiments.study.spec import load_spec

PAPER = ["xcs", "sgxcs", "rbxcs", "sgxcs_terminal"]


def paper_tasks(runs: int, problems: int = 20000) -> list[Task]:
    """The paper's runs in the engine's own order: seed by seed, every model."""
    spec = results.paper_spec(PAPER, runs, problems, 500)
    return [Task(c.key, c.config, s) for s in spec.seeds for c in spec.cells]


def test_the_guided_models_go_first_and_equal_costs_keep_seed_order():
    order = schedule.longest_first(paper_tasks(3))
    guided = ["buttons_sgxcs", "buttons_rbxcs", "buttons_sgxcs_terminal"]
    assert [(t.key, t.seed) for t in order] == [
        *[(k, s) for s in range(3) for k in guided],
        *[("buttons_xcs", s) for s in range(3)],
    ]


def test_the_weights_rank_the_models_as_their_step_costs():
    w = {name: schedule.weight(load(name)) for name in (
        "buttons_xcs", "buttons_qtable", "buttons_sgxcs", "buttons_dqn",
        "buttons_dqn_mlp_qvalue", "buttons_sgxcs_learned")}  # fmt: skip
    assert w["buttons_qtable"] < w["buttons_xcs"] < w["buttons_sgxcs"] < w["buttons_dqn"]
    assert w["buttons_dqn"] < w["buttons_dqn_mlp_qvalue"]
    assert w["buttons_sgxcs"] < w["buttons_sgxcs_learned"]
    more = load("buttons_xcs", ["run.problems=40000"])
    assert schedule.estimate(more) == 2 * schedule.estimate(load("buttons_xcs"))


def test_measured_walls_decide_where_known_and_put_the_others_in_seconds():
    tasks = paper_tasks(1)
    # measured: XCS slower than SGXCS (another machine, another N); RBXCS estimated from them
    measured = {"buttons_xcs": [30.0, 34.0], "buttons_sgxcs": [20.0]}
    costs = dict(zip((t.key for t in tasks), schedule.expected_costs(tasks, measured)))
    assert costs["buttons_xcs"] == 32.0 and costs["buttons_sgxcs"] == 20.0
    seconds_per_unit = (32.0 / schedule.estimate(load("buttons_xcs"))
                        + 20.0 / schedule.estimate(load("buttons_sgxcs"))) / 2  # fmt: skip
    assert costs["buttons_rbxcs"] == pytest.approx(
        seconds_per_unit * schedule.estimate(load("buttons_rbxcs"))
    )
    assert [t.key for t in schedule.longest_first(tasks, measured)] == [
        "buttons_rbxcs", "buttons_sgxcs_terminal", "buttons_xcs", "buttons_sgxcs"]  # fmt: skip
    assert schedule.expected_costs(tasks, {}) == [schedule.estimate(t.config) for t in tasks]


class Recorded(InProcessBackend):
    """Every run in this process, in the order given (``reverse``: backwards), recording it."""

    def __init__(self, reverse: bool = False) -> None:
        super().__init__()
        self.order: list[tuple[str, int]] = []
        self.reverse = reverse

    def run(self, tasks, done) -> None:
        tasks = list(reversed(tasks)) if self.reverse else list(tasks)
        self.order = [(t.key, t.seed) for t in tasks]
        super().run(tasks, done)


def files_of(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.glob("runs/*/*/*"))
            if p.name in ("trials.csv", "task_model.json", "social_model.json",
                          "contingency.json")}  # fmt: skip


def test_a_reproduction_in_another_order_writes_the_same_files(tmp_path):
    spec = results.paper_spec(["xcs", "sgxcs"], 2, 120, 20)
    first, backwards = Recorded(), Recorded(reverse=True)
    a = run_paper(spec, tmp_path / "a", first, progress=False)
    b = run_paper(spec, tmp_path / "b", backwards, progress=False)
    assert first.order == [("buttons_sgxcs", 0), ("buttons_sgxcs", 1), ("buttons_xcs", 0),
                           ("buttons_xcs", 1)]  # fmt: skip
    assert backwards.order == first.order[::-1]
    assert files_of(tmp_path / "a") == files_of(tmp_path / "b") and len(files_of(tmp_path / "a"))
    assert a["summary"] == b["summary"]
    assert (tmp_path / "a" / "summary.json").read_bytes() == (
        tmp_path / "b" / "summary.json"
    ).read_bytes()


SWEEP = """
[sweep]
models = ["xcs", "sgxcs"]
seeds = 2
reference = { model = "xcs" }
[fixed]
run.problems = 80
run.window = 20
[axes]
"env.n_buttons" = [5]
"""


def test_a_sweep_goes_out_longest_first_and_a_resume_orders_by_measured_walls(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    spec = load_spec(path)
    backend = Recorded()
    run_study(spec, tmp_path / "out", backend)
    keys = [c.key for c in spec.cells]
    sg = next(k for k in keys if "buttons_sgxcs" in k)
    assert [k for k, _ in backend.order[:2]] == [sg, sg]
    # a resume: the guided runs' measured walls are there; the missing ones go out by them
    for seed in (0, 1):
        for name in ("summary.json", "trials.csv"):
            (tmp_path / "out" / "runs" / sg / f"seed{seed}" / name).unlink(missing_ok=True)
    again = Recorded()
    result = run_study(spec, tmp_path / "out", again)
    assert again.order == [(sg, 0), (sg, 1)] and result["timing"]["runs_skipped"] == 2


# -- the local backend's workers, started early -------------------------------------------------




def echo(config, seed):
    return {"ok": True, "files": {"seed": str(seed).encode()}, "wall_s": 0.0, "pid": os.getpid()}


linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


@linux
def test_the_started_workers_do_the_runs_and_none_is_left():
    before = children()
    backend = LocalBackend(3, work=echo)
    backend.start()
    started = children() - before
    assert len(started) == 3
    seen = {}
    backend.run([Task("k", {}, s) for s in range(2)], lambda t, o: seen.__setitem__(t.seed, o))
    assert sorted(seen) == [0, 1] and all(o["ok"] for o in seen.values())
    assert {o["pid"] for o in seen.values()} <= started  # the runs were the started workers'
    backend.close()  # waits for the workers that ``run`` told to end
    assert children() - before == set()


@linux
def test_a_refused_study_or_one_with_nothing_to_do_leaves_no_worker(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    before = children()
    with pytest.raises(ValueError, match="unknown XCS parameter"):
        run_study(load_spec(path, overrides=["task.nope=1"]), tmp_path / "bad", LocalBackend(2))
    assert children() - before == set()
    spec = load_spec(path)
    run_study(spec, tmp_path / "out", InProcessBackend())
    result = run_study(spec, tmp_path / "out", LocalBackend(2))  # every run done already
    assert result["timing"]["runs_computed"] == 0 and result["timing"]["runs_skipped"] == 4
    assert children() - before == set()


def mark_start(config, seed):
    """A run that says it has started (a file named by its seed), then returns."""
    (Path(os.environ["SGXCS_TEST_MARKS"]) / f"started{seed}").touch()
    return {"ok": True, "files": {}, "wall_s": 0.0}


def test_a_worker_starts_its_next_run_before_the_last_one_is_stored(tmp_path, monkeypatch):
    """The driver stores a result (its files written and synced) while the worker that sent it
    computes its next run, not before it sends that run."""
    monkeypatch.setenv("SGXCS_TEST_MARKS", str(tmp_path))
    seen = []

    def done(task, outcome):
        if task.seed == 0:  # the next run, seed 1, is already on its way
            deadline = time.monotonic() + 120  # a hang guard, not a timing
            while not (tmp_path / "started1").exists():
                assert time.monotonic() < deadline, "the next run waited for the store"
                time.sleep(0.01)
        seen.append(task.seed)

    LocalBackend(1, work=mark_start).run([Task("k", {}, 0), Task("k", {}, 1)], done)
    assert seen == [0, 1]


def test_the_page_warms_once_when_a_worker_is_free_and_is_cooled_at_the_end(tmp_path):
    """``Page.warm`` comes once fewer runs are left than workers; what it returns is called
    once the page is drawn, and also when the study stops before its page (an error)."""
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    spec = load_spec(path)
    calls: list[str] = []

    class Backend(Recorded):
        jobs = 2

        def run(self, tasks, done):
            def seen(task, outcome):
                calls.append("run")
                done(task, outcome)

            super().run(tasks, seen)

    def warm():
        calls.append("warm")
        return lambda: calls.append("cooled")

    def draw(root, timing=None):
        calls.append("draw")
        return page_of(spec).draw(root, timing=timing)

    page = dataclasses.replace(page_of(spec), draw=draw, warm=warm)
    run_sweep(spec, tmp_path / "out", Backend(), False, page=page)
    # four runs, two workers: warmed once one run is left (a worker is free), cooled last
    assert calls == ["run", "run", "run", "warm", "run", "draw", "cooled"]

    calls.clear()

    def broken(root, timing=None):
        raise OSError("disk full")

    with pytest.raises(OSError):
        run_sweep(spec, tmp_path / "other", Backend(), False,
                  page=dataclasses.replace(page, draw=broken))  # fmt: skip
    assert calls == ["run", "run", "run", "warm", "run", "cooled"]  # no page: cooled all the same
