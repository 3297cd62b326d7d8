"""The experiment loop: problems of one run, explore and exploit alternating, each row written
to ``trials.csv`` as it is produced and the ``summary.json`` at the end.

Files are never left half-written under their final names: rows go to ``trials.csv.partial`` and
the file is renamed when the run completes; ``summary.json`` is written through a rename too. The
final models are saved next to them (``task_model.json``, ``social_model.json``,
``contingency.json``; see ``save_models``) before ``trials.csv`` and ``summary.json`` appear.
``summary.json`` comes last and records the size and SHA-256 of every file of the run (and the
row count of ``trials.csv``; see ``experiments.run.folder``).

Every option is checked (the run is built) before the output folder is touched; the folder is
then locked, so two commands never write one folder. A rerun of a completed run (same config and
seed, every file matching its record) is skipped; a damaged or interrupted one is redone from the
start (runs are deterministic, so the result is the same). Ctrl-C stops a run between two steps:
the rows so far stay in ``trials.csv.partial`` (``Interrupted``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from experiments.run import folder as runfolder
from experiments.run.build import Run, build
from experiments.run.loop import iterate
from experiments.run.metrics import headline
from experiments.run.teaching import TeachingMetrics
from experiments.run.trials import COLUMNS, Trial
from sgxcs import __version__
from sgxcs.files import write_text_atomic
from sgxcs.warm import warm_up


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a run: ``rows`` rows were kept in ``partial`` (None: no output folder)."""

    def __init__(self, partial: Path | None, rows: int):
        kept = f"; their rows are kept in {partial} (a rerun starts over)" if partial else ""
        super().__init__(f"interrupted after {rows} problems{kept}")
        self.partial = partial
        self.rows = rows


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def execute(
    config: dict[str, Any],
    seed: int,
    out: Path | None,
    progress: bool | None = None,
    on_trial: Callable[[Trial], None] | None = None,
    *,
    wait: bool = False,
    replace: bool = False,
    log: Callable[[str], None] = _stderr,
    part_of: Path | None = None,
) -> dict[str, Any]:
    """Run ``config`` with ``seed``; write ``trials.csv`` and ``summary.json`` into ``out``.

    Returns the summary. A verified completed run found in ``out`` (same config and seed) is
    not redone; a damaged one is redone, saying so through ``log``. ``out`` holding a completed
    run of another config or seed is refused unless ``replace``; a folder of another kind (a
    study, a reproduction, a teaching session) or owner is always refused (``runfolder.claim``:
    ``part_of``, the study or reproduction the run belongs to). ``wait``: wait for another
    writer of ``out`` to finish (else refuse at once)."""
    run = build(config, seed)  # every refusal comes before the output folder is touched
    if out is None:
        return _execute(run, None, progress, on_trial)
    runfolder.check_claim(Path(out), "run", part_of)  # before the lock file is written there
    out = runfolder.prepare(Path(out), "--out")
    with runfolder.locked(out / runfolder.LOCK, block=wait):
        runfolder.check_claim(out, "run", part_of)
        check = runfolder.verify(out, run.config, run.seed)
        if check.status == "ok":
            return check.summary
        if check.status == "other" and not replace:
            raise ValueError(
                f"{out} already holds a completed run of another config or seed "
                f"({out / runfolder.SUMMARY}); choose another --out or remove that folder"
            )
        runfolder.claim(out, "run", part_of)  # the first write
        if check.status == "bad":
            log(f"sgxcs: {check.why}; redoing the run")
        runfolder.forget(out)
        runfolder.remove_stale(out)
        return _execute(run, out, progress, on_trial)


def _execute(
    run: Run, out: Path | None, progress: bool | None, on_trial: Callable[[Trial], None] | None
) -> dict[str, Any]:
    warm_up()  # the compiled XCS routines load now, not inside the timed loop
    trials: list[Trial] = []  # read as rows by the summary's headline
    partial = out / runfolder.PARTIAL if out is not None else None
    f = open(partial, "w", newline="") if partial is not None else None
    write = f.write if f is not None else None
    if write is not None:
        write(",".join(COLUMNS) + "\n")
    bar = _progress(run, progress)
    teaching = TeachingMetrics.for_run(run)  # None: unguided (no probe, no cost)
    start = time.perf_counter()
    interrupted = False
    try:
        for trial in iterate(run):
            trials.append(trial)
            if write is not None:
                write(trial.line())
            if teaching is not None:
                teaching.after(trial)
            if on_trial is not None:
                on_trial(trial)
            if bar is not None:
                bar.update(1)
        wall = time.perf_counter() - start
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        if f is not None:
            f.flush()
            os.fsync(f.fileno())
            f.close()
    if interrupted:
        # the count is the file's, whichever statement the interrupt landed on
        raise Interrupted(partial, _whole_rows(partial) if partial else len(trials))
    summary = make_summary(run, trials, wall)
    if teaching is not None:
        summary["teaching"] = teaching.summary()
    if out is not None:
        models = save_models(run, out)
        files = {runfolder.TRIALS: partial, **{p.name: p for p in models}}
        summary["files"] = runfolder.record(files)
        os.replace(partial, out / runfolder.TRIALS)
        write_text_atomic(out / runfolder.SUMMARY, json.dumps(summary, indent=2) + "\n")
    return summary


def _whole_rows(partial: Path) -> int:
    """The rows kept in an interrupted run's ``partial`` file, cut back to its last whole line
    (an interrupt may land between a Trial and its line, or inside a write)."""
    data = partial.read_bytes()
    whole = data[: data.rfind(b"\n") + 1]
    if len(whole) != len(data):
        with open(partial, "r+b") as f:
            f.truncate(len(whole))
    return max(whole.count(b"\n") - 1, 0)


def save_models(run: Run, out: Path) -> list[Path]:
    """Save the run's final models next to its trials: ``task_model.json``,
    ``social_model.json`` (through the models' ``save(path)``, under the suffix
    ``Model.save_suffix`` names; None: the model saves nothing) and ``contingency.json`` (the
    contingency's ``to_dict()``, where it gives one).

    Every file is written atomically (``Model.save`` promises it), so none is ever
    half-written. Returns the files written.
    """
    written: list[Path] = []
    agent = run.agent
    for name, model in (("task_model", agent.task_model), ("social_model", agent.social_model)):
        if model is None or model.save_suffix is None:
            continue
        path = out / f"{name}{model.save_suffix}"
        model.save(path)  # Model.save writes atomically
        written.append(path)
    data = agent.contingency.to_dict() if agent.contingency is not None else None
    if data is not None:
        path = out / "contingency.json"
        write_text_atomic(path, json.dumps(data) + "\n")
        written.append(path)
    return written


def make_summary(run: Run, trials: list[Trial], wall: float) -> dict[str, Any]:
    """A completed run's ``summary.json`` (less its file records): its config and seed, the
    version, its size and speed, and its headline figures."""
    N = run.agent.task_model.capacity
    rs = run.settings
    return {
        "config": run.config,
        "seed": run.seed,
        "version": __version__,
        "problems": len(trials),
        "wall_s": round(wall, 3),
        "problems_per_s": round(len(trials) / wall, 1) if wall > 0 else None,
        "headline": headline(rs.headline, trials, rs.window, N, **_optimum(run)),
    }


def _optimum(run: Run) -> dict[str, float]:
    """The task's optimum for the headline's optimum figure (``metrics.headline``): a maze's
    mean optimal steps (expected, under slips), a slippery button task's optimal mean reward
    (without slips the convergence criterion is the optimum: nothing to add)."""
    task, kind = run.env.unwrapped, run.settings.headline
    if kind == "maze" and isinstance(getattr(task, "mean_optimal_steps", None), float):
        return {"optimal_steps": task.mean_optimal_steps}
    if kind == "convergence" and getattr(task, "slip", 0.0) > 0.0:
        reward = getattr(task, "mean_optimal_reward", None)
        if isinstance(reward, float):
            return {"optimal_reward": reward,
                    "optimal_reward_sd": float(getattr(task, "optimal_reward_sd", 0.0))}
    return {}


def completed(out: Path, config: dict[str, Any], seed: int) -> dict[str, Any] | None:
    """The summary of the completed run of ``config`` and ``seed`` in ``out``, or None when
    ``out`` holds no such run whose files match their record (nothing, a partial or damaged
    run, or one of another config or seed; ``runfolder.verify`` says which)."""
    if not Path(out).is_dir():
        return None
    check = runfolder.verify(Path(out), config, seed)
    return check.summary if check.status == "ok" else None


def _progress(run: Run, progress: bool | None):
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(total=run.settings.problems, desc=f"{run.config['run'].get('name', 'run')} "
                f"seed {run.seed}", unit="problem", mininterval=0.5)  # fmt: skip
