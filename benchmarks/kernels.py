"""Where the compiled XCS step spends its time, on a real population (a benchmark: no timing is
asserted anywhere).

    python benchmarks/kernels.py                      # buttons_xcs: 4000 problems, 2000 replayed
    python benchmarks/kernels.py mux11 --problems 6000 --replay 4000
    python benchmarks/kernels.py woods2 --set task.N=400 --repeat 7

A run of CONFIG (through ``experiments.run``, seed --seed) grows a real population in --problems
problems; the compiled entry-point calls of the next --replay problems are recorded with their
arguments, after a copy of every XCS population and random state. Then:

- each routine of a step is timed in a compiled loop on that copy (the Task Model's): match set,
  prediction array, action set, the rows of a remembered [A] after a GA's moves
  (``member_rows``) and by uid (``rows_of``), INSERT IN POPULATION's identical row, a GA
  child's INSERT + DELETE FROM POPULATION, and a whole RUN GA in an [A] (made due: two
  children, their INSERTs and DELETEs); in µs per call and as a share of one ``act_step``;
- the recorded calls are replayed from the copy as the Python side makes them (the compiled part
  of the run), per entry point, best of --repeat, and checked to end in the populations the run
  ended in.

``--clock cpu`` (a machine other work shares): the routines timed by the process's CPU time,
and the replay's spans scaled by its CPU time over its wall time.

To compare two versions of the code, run it in both checkouts (``cd other && python
benchmarks/kernels.py``, or ``PYTHONPATH=other``), back to back: the same CONFIG, seed and
sizes give the same population and the same calls.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit
from numba.typed import List

import sgxcs
from experiments.run import config as run_config
from experiments.run.build import build
from experiments.run.loop import iterate
from sgxcs import cycle, guided, guided_learn
from sgxcs.ga import delete_from_population, ga_from, run_ga
from sgxcs.population import (
    META_MACRO,
    action_set,
    columns,
    find_identical,
    insert_in_population,
    match_set,
    member_rows,
    remember_set,
    remove,
    rows_of,
)
from sgxcs.warm import warm_up
from sgxcs.xcs import XCS

#: Every compiled entry point an XCS calls past numba's dispatcher, by name: sgxcs.cycle's and
#: sgxcs.guided's and sgxcs.guided_learn's (these take both models' populations and generators).
_MODULES = (cycle, guided, guided_learn)
ENTRY_POINTS = {
    name: value for module in _MODULES for name, value in vars(module).items()
    if isinstance(value, cycle._Compiled)
}  # fmt: skip


# -- the routines, each timed in a compiled loop --------------------------------------------------


@njit
def time_match_set(T, states, reps):
    P = columns(T)
    k = 0
    for _ in range(reps):
        for s in range(states.shape[0]):
            k += match_set(P, states[s]).shape[0]
    return k


@njit
def time_prediction_array(T, states, n_actions, reps):
    P = columns(T)
    msets = [match_set(P, states[s]) for s in range(states.shape[0])]
    total = 0.0
    for _ in range(reps):
        for m in msets:
            system, _, _ = cycle.prediction_array(P, m, n_actions, False)
            total += system[0]
    return total


@njit
def time_action_set(T, states, n_actions, reps):
    P = columns(T)
    msets = [match_set(P, states[s]) for s in range(states.shape[0])]
    k = 0
    for r in range(reps):
        for m in msets:
            k += action_set(P, m, r % n_actions).shape[0]
    return k


@njit
def action_sets(T, states, n_actions):
    """[A] of every state (its action: the state's index modulo the actions): rows and uids."""
    P = columns(T)
    rows = [action_set(P, match_set(P, states[s]), s % n_actions) for s in range(len(states))]
    return rows, [P.uid[r] for r in rows]


@njit
def time_member_rows(T, rows, sets, version, reps):
    """Each [A] remembered as formed at ``version`` (rows have moved since: the caller removed
    a row), then its rows asked for by uid: what a step's ``remember_set`` and the next step's
    ``member_rows`` do."""
    P = columns(T)
    k = 0
    for _ in range(reps):
        for j in range(len(sets)):
            remember_set(P, rows[j], version)
            k += member_rows(P, sets[j]).shape[0]
    return k


@njit
def time_rows_of(T, sets, reps):
    P = columns(T)
    k = 0
    for _ in range(reps):
        for uids in sets:
            k += rows_of(P, uids).shape[0]
    return k


@njit
def time_find_identical(T, reps):
    """Half the searches find the row (its own condition and action), half find none."""
    P = columns(T)
    n = P.meta[META_MACRO]
    k = 0
    for r in range(reps):
        i = (r * 7919) % n
        k += find_identical(P, P.cond[i], P.act[i] + (r & 1) * 1000)
    return k


@njit
def time_child(T, ga, rng, reps):
    """A GA child's INSERT IN POPULATION (a row's condition with another action) and the
    DELETE FROM POPULATION it causes."""
    P = columns(T)
    g = ga_from(ga)
    rows = np.empty(0, dtype=np.int64)
    k = 0
    for r in range(reps):
        i = (r * 7919) % P.meta[META_MACRO]
        child = P.cond[i].copy()
        insert_in_population(P, child, (P.act[i] + 1) % g.n_actions, 10.0, 0.0, 0.01, 1.0, 0, 0.04)
        k += delete_from_population(P, g, rng, rows)
    return k


@njit
def time_ga(T, states, ga, rng, reps):
    """RUN GA in [A] of a state, made due (its two children, their INSERTs and DELETEs), [A]
    formed again each time from the population as the GAs before left it."""
    P = columns(T)
    g = ga_from(ga)
    k = 0
    for r in range(reps):
        s = r % states.shape[0]
        aset = action_set(P, match_set(P, states[s]), s % g.n_actions)
        k += run_ga(P, aset, states[s], 1_000_000_000 + r * 1000, g, rng)
    return k


def best_of(repeat, restore, f, *args, clock=time.perf_counter) -> float:
    """The shortest of ``repeat`` timed calls (after one untimed), the state restored before
    each, by ``clock``."""
    restore()
    f(*args)
    times = []
    for _ in range(repeat):
        restore()
        start = clock()
        f(*args)
        times.append(clock() - start)
    restore()
    return min(times)


# -- the run, its recorded calls and their replay -------------------------------------------------


def xcs_models(run) -> list[XCS]:
    agent = run.agent
    return [m for m in (agent.task_model, agent.social_model) if isinstance(m, XCS)]


def record(name, overrides, seed, problems, replay):
    """Run ``problems`` problems, copy the XCS states, record the compiled calls of ``replay``
    more. Returns (models, snapshots, calls, final populations, states seen)."""
    config = run_config.load(name, [*overrides, f"run.problems={problems + replay}"])
    run = build(config, seed)
    models = xcs_models(run)
    by_packed = {id(m.population.packed): k for k, m in enumerate(models)}
    calls, states, snapshots = [], [], []
    recording = [False]

    resolved = {}

    def recorder(entry, comp):
        def call(*args):
            if recording[0]:
                k = by_packed[id(args[0])]
                binds = [(j, "packed", by_packed[id(a)]) for j, a in enumerate(args)
                         if id(a) in by_packed]  # fmt: skip
                binds += [(j, "rng", m) for j, a in enumerate(args)
                          for m, model in enumerate(models) if a is model.rng]  # fmt: skip
                kept = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
                calls.append((entry, k, binds, kept))
                if entry == "_ACT_STEP" and k == 0:
                    states.append(args[1].copy())
            result = resolved[entry](*args)
            if comp.call is not call:  # resolved on its first call: keep the resolved one
                resolved[entry], comp.call = comp.call, call
            return result

        resolved[entry] = comp.call
        return call

    for entry, comp in ENTRY_POINTS.items():
        comp.call = recorder(entry, comp)
    try:
        for trial in iterate(run):
            if trial.problem == problems - 1:
                snapshots = [
                    ([a.copy() for a in m.population.packed], m.rng.copy()) for m in models
                ]
                recording[0] = True
    finally:
        for entry, comp in ENTRY_POINTS.items():
            comp.call = resolved[entry]
    finals = [[a.copy() for a in m.population.packed] for m in models]
    return models, snapshots, calls, finals, np.array(states)


def restorer(models, snapshots):
    def restore():
        for m, (arrays, rng) in zip(models, snapshots):
            for a, saved in zip(m.population.packed, arrays):
                np.copyto(a, saved)
            np.copyto(m.rng, rng)

    return restore


def replay(models, calls, entries, cpu=False):
    """The recorded calls, in order, on the models' current state; seconds per entry point
    (``cpu``: each call's wall span scaled by the replay's CPU time over its wall time, the
    time the process waited for a core left out)."""
    bound = []
    for entry, _k, binds, args in calls:
        a = list(args)
        for j, kind, m in binds:
            a[j] = models[m].population.packed if kind == "packed" else models[m].rng
        bound.append((entries[entry].call, entry, tuple(a)))
    spent = dict.fromkeys(entries, 0.0)
    clock = time.perf_counter
    wall, cpu_start = clock(), time.process_time()
    for f, entry, a in bound:
        start = clock()
        f(*a)
        spent[entry] += clock() - start
    if cpu:
        scale = (time.process_time() - cpu_start) / (clock() - wall)
        spent = {entry: seconds * scale for entry, seconds in spent.items()}
    return spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", nargs="?", default="buttons_xcs")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="S.K=V")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--problems", type=int, default=4000, help="problems before the snapshot")
    ap.add_argument("--replay", type=int, default=2000, help="problems recorded and replayed")
    ap.add_argument("--repeat", type=int, default=5, help="timed repeats (best taken)")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="cpu: CPU time, for a machine that other work shares",
    )
    args = ap.parse_args()

    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    warm_up()
    models, snapshots, calls, finals, states = record(
        args.config, args.overrides, args.seed, args.problems, args.replay
    )
    restore = restorer(models, snapshots)
    entries = dict(ENTRY_POINTS)

    # the replay: best total of the repeats, its split by entry point
    runs = []
    for _ in range(args.repeat + 1):
        restore()
        runs.append(replay(models, calls, entries, args.clock == "cpu"))
    exact = all(
        all(np.array_equal(a, b) for a, b in zip(m.population.packed, final))
        for m, final in zip(models, finals)
    )
    runs = runs[1:]  # the first one loads what was not loaded yet
    best = min(runs, key=lambda s: sum(s.values()))
    counts = {entry: sum(1 for c in calls if c[0] == entry) for entry in entries}
    model = models[0]
    T = model.population.packed
    restore()
    print(f"{sgxcs.__file__}: {args.config} seed {args.seed}, after {args.problems} problems "
          f"{model.population.n_macro} macro / {model.population.n_micro} micro-classifiers; "
          f"{args.replay} problems replayed ({len(calls)} calls), end state "
          f"{'identical to the run' if exact else 'DIFFERENT from the run'}")  # fmt: skip
    total = sum(best.values())
    print(f"\nreplay (best of {args.repeat}, {args.clock} clock): {total:.3f} s compiled")
    for entry in entries:
        if counts[entry]:
            per = best[entry] / counts[entry] * 1e6
            print(f"  {entry[1:].lower():20s} {counts[entry]:7d} calls {best[entry]:7.3f} s "
                  f"{per:8.2f} µs/call")  # fmt: skip
    step_us = best["_ACT_STEP"] / max(counts["_ACT_STEP"], 1) * 1e6

    # the routines, on the snapshot of the Task Model
    n_actions = model.n_actions
    states = states[: min(len(states), 500)]
    rows, sets = action_sets(T, states, n_actions)
    keep = [j for j in range(len(sets)) if len(sets[j]) > 0]
    rows, sets = List([rows[j] for j in keep]), List([sets[j] for j in keep])
    version = int(model.population.version)
    ga = model._g
    reps = 20
    rows = [
        ("match set", len(states) * reps, time_match_set, (T, states, reps)),
        ("prediction array", len(states) * reps, time_prediction_array,
         (T, states, n_actions, reps)),
        ("action set", len(states) * reps, time_action_set, (T, states, n_actions, reps)),
        ("remember [A] + member_rows", len(sets) * reps, time_member_rows,
         (T, rows, sets, version, reps)),
        ("rows_of [A]", len(sets) * reps, time_rows_of, (T, sets, reps)),
        ("find_identical", 4000, time_find_identical, (T, 4000)),
        ("GA child: insert + delete", 500, time_child, (T, ga, model.rng, 500)),
        ("GA in [A] (2 children), made due", 500, time_ga, (T, states, ga, model.rng, 500)),
    ]  # fmt: skip
    print(f"\nroutines on the snapshot (best of {args.repeat}; an act_step call: {step_us:.2f} µs)")
    for label, n, f, fargs in rows:
        if f is time_member_rows:

            def moved():
                restore()
                remove(columns(T), 0)  # as a GA's deletion would: the last row moves to row 0

            seconds = best_of(args.repeat, moved, f, *fargs, clock=clock)
        else:
            seconds = best_of(args.repeat, restore, f, *fargs, clock=clock)
        per = seconds / n * 1e6
        print(f"  {label:33s} {per:8.3f} µs  {per / step_us:6.1%} of act_step")


if __name__ == "__main__":
    main()
