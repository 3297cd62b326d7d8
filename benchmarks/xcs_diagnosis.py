"""Why an XCS run on a multiplexer misses "the last 1000 exploit problems all correct", and a
side-by-side of core options over the benchmarks.

    python benchmarks/xcs_diagnosis.py diagnose mux20 --seed 2 [--trace 2500] [--set task.N=2000]
    python benchmarks/xcs_diagnosis.py sweep --seeds 1 2 3 4 5 --json sweep.json \\
        --candidate base= --candidate old_err=task.error_update='"old_prediction"'

``diagnose`` runs the problems of ``sgxcs run CONFIG --seed S`` through the raw loop of
``sgxcs bench`` (the same calls, so the same result) and then reports, from the final population:
the exploit inputs answered wrongly in the last 1000 exploit problems, the greedy answer on every
input (all 2^L of them up to L = 24), and for each wrong input the rules of [M] with their p, ε,
F, exp, num, action-set size, deletion vote and their *true* payoff (the fraction of the inputs
they match on which their action is right: an overgeneral rule lies strictly between 0 and 1). It
also follows every rule through the last ``--watch`` explore problems and reports how the rules
that answer wrongly at the end got their numerosity (created, +1 from the GA: a subsumed or
identical child, +k from action-set subsumption) and how many accurate-looking overgeneral rules
(ε < ε0, exp > θsub: allowed to subsume) the population holds.

``sweep`` runs every candidate (a name and a comma-separated list of ``--set`` overrides) on the
multiplexers (explore problems to the 1000-streak) and on the mazes (mean steps of the last
1000 exploit problems) with each seed, sequentially, and prints candidate x benchmark medians
and the per-seed figures. Mazes go through ``experiments.run.execute.execute`` (``sgxcs run``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

# the checkout this file is in, not whichever one the venv installed
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from experiments import bench  # noqa: E402
from experiments.analysis import stats  # noqa: E402
from experiments.run import config as cfg  # noqa: E402
from experiments.run.metrics import BENCHMARK_WINDOW, first_streak  # noqa: E402


def streak(outcomes: list[int]) -> int | None:
    """Explore problems until 1000 exploit problems in a row were correct: the run's one
    streak (``metrics.first_streak``; exploit j comes after j explores)."""
    return first_streak(outcomes, BENCHMARK_WINDOW)


REWARD = 1000.0


# -- the run --------------------------------------------------------------------------------
def mux_run(name: str, seed: int, overrides: list[str], problems: int | None = None,
            watch: int = 0, trace: int = 0, on_error=None):  # fmt: skip
    """The raw loop of ``sgxcs run NAME --seed S --set ...`` on a multiplexer; returns the
    model, the task, the exploit outcomes and the watch record of the last ``watch`` explore
    problems (see ``Watch``). ``trace``: print ``trace_line`` every that many explore problems.
    ``on_error(model, x, y, explore)``: called on every wrong exploit answer, before learning
    goes on."""
    base = cfg.load(name, overrides)
    n = int(problems if problems is not None else base["run"]["problems"])
    config = cfg.load(name, list(overrides) + [f"run.problems={n}", 'run.exploit_learning="none"'])
    task = bench.mux_task(config, n, seed)
    n_inputs = task.X.shape[1]
    model = bench.sgxcs_model(config, n_inputs, 2, seed)
    act, learn = model.act, model.learn
    X, Y = task.X, task.Y.tolist()
    outcomes: list[int] = []
    watcher = Watch(model) if watch else None
    start_watch = n - 2 * watch
    for i in range(n):
        x, y = X[i], Y[i]
        if i % 2 == 0:
            a = act(x, True)
            if watcher is not None and i >= start_watch:
                watcher.before()
                learn(x, a, REWARD if a == y else 0.0, None, True)
                watcher.after(i // 2)
            else:
                learn(x, a, REWARD if a == y else 0.0, None, True)
        else:
            outcomes.append(int(act(x, False) == y))
            if on_error is not None and not outcomes[-1]:
                on_error(model, x, y, i // 2 + 1)
            if trace and (i // 2 + 1) % trace == 0:
                print(trace_line(model, i // 2 + 1, outcomes), flush=True)
    return model, task, outcomes, watcher


def address_bits(n_inputs: int) -> int:
    k = 1
    while k + 2**k < n_inputs:
        k += 1
    return k


def trace_line(model, explore: int, outcomes: list[int]) -> str:
    """The state of the population after ``explore`` explore problems: exploit accuracy of
    the last 1000, macro-classifiers, the rules of the optimal population [O] present (address
    and addressed bit specific, every other bit '#'; both actions), the micro-classifiers of
    overgeneral rules, overgeneral rules that look accurate (ε < ε0), and the share of the
    population's fitness held by rules with exp < 1/β (young rules, still on the MAM rates)."""
    from sgxcs.xcs import condition_string

    P = model.population
    c = model.config
    n = P.n_macro
    k = address_bits(model.n_inputs)
    optimal = og_micro = og_acc = 0
    young_f = 0.0
    total_f = float(P.fit[:n].sum())
    for i in range(n):
        cond = condition_string(P.cond[i])
        t = true_payoff(cond, int(P.act[i]), k)
        if 0.0 < t < 1.0:
            og_micro += int(P.num[i])
            og_acc += int(P.err[i] < c.epsilon0)
        elif "#" not in cond[:k] and cond.count("#") == len(cond) - k - 1:
            optimal += int(cond[k + int(cond[:k], 2)] != "#")
        if P.exp[i] < 1.0 / c.beta:
            young_f += float(P.fit[i])
    acc = statistics.fmean(outcomes[-1000:])
    every = greedy_everywhere(model, k)
    wrong = f"  greedy wrong on {every['wrong'] + every['tie']:7d} inputs" if every else ""
    return (f"explore {explore:6d}  accuracy {acc:.3f}  macro {n:5d}  [O] {optimal:3d}/"
            f"{2 ** (k + 2)}  overgeneral micro {og_micro:5d}  overgeneral with ε<ε0 {og_acc:4d}"
            f"  young fitness share {young_f / total_f if total_f else 0:.3f}{wrong}")  # fmt: skip


class Watch:
    """Numerosity changes of every macro-classifier (by uid) over a window of explore steps:
    created (with the step), +1 steps (GA: a child subsumed by or identical to it), +k steps
    with rules of its action set gone at once (action-set subsumption), deletions."""

    def __init__(self, model):
        self.P = model.population
        self.born: dict[int, int] = {}
        self.ga_plus: dict[int, int] = defaultdict(int)
        self.as_plus: dict[int, int] = defaultdict(int)
        self.lost: dict[int, int] = defaultdict(int)
        self._uids = self._nums = None

    def _snap(self):
        n = self.P.n_macro
        return self.P.uid[:n].copy(), self.P.num[:n].copy()

    def before(self) -> None:
        self._uids, self._nums = self._snap()

    def after(self, step: int) -> None:
        uids, nums = self._snap()
        old = dict(zip(self._uids.tolist(), self._nums.tolist()))
        new = dict(zip(uids.tolist(), nums.tolist()))
        vanished = sum(v for u, v in old.items() if u not in new)
        for u, v in new.items():
            if u not in old:
                self.born[u] = step
            elif v > old[u]:
                gain = v - old[u]
                if gain > 1 and vanished:
                    self.as_plus[u] += gain
                else:
                    self.ga_plus[u] += gain
            elif v < old[u]:
                self.lost[u] += old[u] - v


# -- the truth about a rule ------------------------------------------------------------------
def true_payoff(cond: str, action: int, k: int) -> float:
    """The fraction of the inputs matched by ``cond`` on which ``action`` is the multiplexer's
    answer (each matched input equally likely): 1 or 0 for an accurate rule, in between for an
    overgeneral one."""
    addresses = [0]
    for j in range(k):
        c = cond[j]
        bits = [0, 1] if c == "#" else [int(c)]
        addresses = [(a << 1) | b for a in addresses for b in bits]
    right = 0.0
    for a in addresses:
        c = cond[k + a]
        right += 0.5 if c == "#" else float(int(c) == action)
    return right / len(addresses)


@njit(cache=True)
def _greedy_all(care, value, act, pred, fit, n, L, k):
    """For every input u (bit j of u = input j): 1 when the highest system prediction is the
    right answer alone, 0 when wrong, 2 on a tie of both actions, 3 when an action is unmatched."""
    out = np.empty(1 << L, dtype=np.int8)
    for u in range(1 << L):
        xw = np.uint64(u)
        ws = np.zeros(2)
        fs = np.zeros(2)
        for i in range(n):
            if (xw ^ value[i, 0]) & care[i, 0]:
                continue
            ws[act[i]] += pred[i] * fit[i]
            fs[act[i]] += fit[i]
        addr = 0
        for j in range(k):
            addr = (addr << 1) | ((u >> j) & 1)
        y = (u >> (k + addr)) & 1
        if fs[0] == 0.0 or fs[1] == 0.0:
            out[u] = 3
            continue
        s0 = ws[0] / fs[0]
        s1 = ws[1] / fs[1]
        if s0 == s1:
            out[u] = 2
        else:
            out[u] = 1 if (s1 > s0) == (y == 1) else 0
    return out


def greedy_everywhere(model, k: int) -> dict[str, int] | None:
    """How the greedy answer does on every input (None above 24 inputs)."""
    L = model.n_inputs
    if L > 24:
        return None
    P = model.population
    n = P.n_macro
    res = _greedy_all(P.care[:n], P.value[:n], P.act[:n], P.pred[:n], P.fit[:n], n, L, k)
    counts = np.bincount(res, minlength=4)
    return {"inputs": int(1 << L), "right": int(counts[1]), "wrong": int(counts[0]),
            "tie": int(counts[2]), "unmatched_action": int(counts[3])}  # fmt: skip


# -- the report ---------------------------------------------------------------------------------
def rule_rows(model, rows: np.ndarray, k: int, watcher: Watch | None) -> list[dict[str, Any]]:
    from sgxcs.xcs import condition_string

    P = model.population
    c = model.config
    n = P.n_macro
    mean_f = float(P.fit[:n].sum() / P.num[:n].sum())
    votes = []
    for i in range(n):
        v = P.aset[i] * P.num[i]
        mf = P.fit[i] / P.num[i]
        if P.exp[i] > c.theta_del and mf < c.delta * mean_f:
            v *= mean_f / mf
        votes.append(v)
    mean_vote = float(np.mean(votes))
    out = []
    for i in rows:
        cond = condition_string(P.cond[i])
        uid = int(P.uid[i])
        row = {
            "cond": cond, "act": int(P.act[i]), "p": round(float(P.pred[i]), 1),
            "err": round(float(P.err[i]), 2), "F": round(float(P.fit[i]), 4),
            "F/num": round(float(P.fit[i] / P.num[i]), 4), "exp": int(P.exp[i]),
            "num": int(P.num[i]), "as": round(float(P.aset[i]), 1),
            "true": round(true_payoff(cond, int(P.act[i]), k), 4),
            "vote/mean": round(votes[i] / mean_vote, 2),
            "subsumer": bool(P.exp[i] > c.theta_sub and P.err[i] < c.epsilon0),
            "uid": uid,
        }  # fmt: skip
        if watcher is not None:
            row["born"] = watcher.born.get(uid, "before")
            row["ga+"] = watcher.ga_plus.get(uid, 0)
            row["as+"] = watcher.as_plus.get(uid, 0)
            row["deleted-"] = watcher.lost.get(uid, 0)
        out.append(row)
    return out


def overgeneral_summary(model, k: int) -> dict[str, Any]:
    """Counts of overgeneral rules in the final population, and of those allowed to subsume."""
    from sgxcs.xcs import condition_string

    P = model.population
    c = model.config
    n = P.n_macro
    og = og_sub = og_micro = 0
    worst: list[tuple[float, int]] = []
    for i in range(n):
        t = true_payoff(condition_string(P.cond[i]), int(P.act[i]), k)
        if 0.0 < t < 1.0:
            og += 1
            og_micro += int(P.num[i])
            if P.exp[i] > c.theta_sub and P.err[i] < c.epsilon0:
                og_sub += 1
                worst.append((float(P.num[i]), i))
    return {"overgeneral_macro": og, "overgeneral_micro": og_micro,
            "overgeneral_subsumers": og_sub,
            "overgeneral_subsumer_rows": [i for _, i in sorted(worst, reverse=True)]}  # fmt: skip


def diagnose(args: argparse.Namespace) -> int:
    from sgxcs.population import match_set

    t0 = time.perf_counter()
    shown_errors = []

    def at_error(model, x, y, explore):
        """The rules of [M] at the moment of a wrong exploit answer after --errors-after."""
        if args.errors_after is None or explore <= args.errors_after:
            return
        if len(shown_errors) >= args.inputs:
            return
        shown_errors.append(explore)
        k = address_bits(model.n_inputs)
        pred = model.predict(x)
        print(f"\nwrong exploit answer after {explore} explore problems: input "
              f"{''.join(map(str, x))} answer {y}; system prediction "
              f"{[round(float(v), 1) for v in pred.system]}")  # fmt: skip
        rows = rule_rows(model, match_set(model.population.arrays, x), k, None)
        rows.sort(key=lambda r: (r["act"], -r["F"]))
        print_rows(rows)

    model, task, outcomes, watcher = mux_run(args.config, args.seed, args.set, args.problems,
                                             args.watch, args.trace, at_error)  # fmt: skip
    k = address_bits(task.X.shape[1])
    n_exploit = len(outcomes)
    first = streak(outcomes)
    last = outcomes[-1000:]
    print(f"{args.config} seed {args.seed} {' '.join(args.set)}: explore problems to 1000 correct "
          f"{first if first is not None else 'never'}; accuracy of the last 1000 exploit problems "
          f"{statistics.fmean(last):.4f}; population {model.size()} macro / "
          f"{model.micro_size()} micro ({time.perf_counter() - t0:.1f}s)")  # fmt: skip
    every = greedy_everywhere(model, k)
    if every is not None:
        print(f"greedy answer on every input: {json.dumps(every)}")
    og = overgeneral_summary(model, k)
    print(
        f"overgeneral rules: {og['overgeneral_macro']} macro / {og['overgeneral_micro']} micro; "
        f"of them allowed to subsume (exp > θsub, ε < ε0): {og['overgeneral_subsumers']}"
    )
    # the wrong exploit inputs of the last 1000 exploit problems (exploit j is problem 2j + 1)
    wrong: dict[bytes, tuple[int, list[int]]] = {}
    for j in range(n_exploit - len(last), n_exploit):
        if not outcomes[j]:
            x = task.X[2 * j + 1]
            wrong.setdefault(x.tobytes(), (int(task.Y[2 * j + 1]), []))[1].append(j)
    print(
        f"wrong exploit problems in the last 1000: {sum(1 - o for o in last)} "
        f"({len(wrong)} distinct inputs)"
    )
    P = model.population
    shown = 0
    for key, (y, js) in wrong.items():
        if shown >= args.inputs:
            break
        shown += 1
        x = np.frombuffer(key, dtype=np.int8)
        pred = model.predict(x)
        print(f"\ninput {''.join(map(str, x))} answer {y}; wrong at exploit problems "
              f"{js[:5]}{'...' if len(js) > 5 else ''}; system prediction "
              f"{[round(float(v), 1) for v in pred.system]} (explore problems seen with it: "
              f"{int((task.X[0::2] == x).all(axis=1).sum())})")  # fmt: skip
        mset = match_set(P.arrays, x)
        rows = rule_rows(model, mset, k, watcher)
        rows.sort(key=lambda r: (r["act"], -r["F"]))
        print_rows(rows)
    if og["overgeneral_subsumer_rows"] and args.inputs:
        print("\novergeneral rules allowed to subsume (most numerous first)")
        print_rows(rule_rows(model, np.array(og["overgeneral_subsumer_rows"][: args.top]), k,
                             watcher))  # fmt: skip
    return 0


def print_rows(rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    widths = {key: max(len(key), *(len(str(r[key])) for r in rows)) for key in keys}
    print("  ".join(key.ljust(widths[key]) for key in keys))
    for r in rows:
        print("  ".join(str(r[key]).ljust(widths[key]) for key in keys))


# -- mazes ------------------------------------------------------------------------------------
def diagnose_maze(args: argparse.Namespace) -> int:
    """The greedy policy at the end of a maze run, cell by cell, against the true Q values."""
    from experiments.run.build import build
    from experiments.run.loop import iterate

    overrides = list(args.set) + [f'run.exploit_learning="{args.exploit_learning}"']
    config = cfg.load(args.config, overrides)
    run = build(config, args.seed)
    steps = [t.steps for t in iterate(run) if t.mode == "exploit"]
    model = run.agent.task_model
    env = run.env.unwrapped
    grid = env.grid
    gamma = model.config.gamma
    print(f"{args.config} seed {args.seed} {' '.join(overrides)}: mean steps of the last 1000 "
          f"exploit problems {statistics.fmean(steps[-1000:]):.3f} (optimal "
          f"{env.mean_optimal_steps:.3f}); problems at the 50-step limit "
          f"{sum(s >= 50 for s in steps[-1000:])}; population {model.size()} macro")  # fmt: skip
    cells = list(grid.empty_cells)
    greedy: dict[Any, int] = {}
    bad = []
    for c in cells:
        pred = model.predict(env.observation_at(c))
        sysp = np.where(pred.support, pred.system, -np.inf)
        a = int(np.argmax(sysp))
        greedy[c] = a
        d = grid.distances[c]
        true_q = [1000.0 * gamma ** grid.distances[grid.move(c, b)] for b in range(8)]
        if grid.distances[grid.move(c, a)] != d - 1:
            bad.append((c, d, a, sysp, true_q))
    loops = 0
    for c in cells:  # follow the greedy policy (first best action) from every cell
        seen, cur, n = set(), c, 0
        while cur in greedy and cur not in seen and n < 50:
            seen.add(cur)
            cur = grid.move(cur, greedy[cur])
            n += 1
        loops += int(cur in greedy)
    print(f"cells whose greedy action is not optimal: {len(bad)} of {len(cells)}; cells whose "
          f"greedy path never reaches food: {loops}")  # fmt: skip
    for c, d, a, sysp, true_q in bad[: args.inputs]:
        print(
            f"\ncell {c} (distance {d}) greedy action {a} -> distance "
            f"{grid.distances[grid.move(c, a)]}"
        )
        print("  system prediction " + " ".join(f"{v:7.1f}" for v in sysp))
        print("  true Q            " + " ".join(f"{v:7.1f}" for v in true_q))
        print_rows(maze_rules(model, env.observation_at(c), a))
    return 0


def maze_rules(model, x: np.ndarray, action: int) -> list[dict[str, Any]]:
    """The rules of [A](x, action), fittest first."""
    from sgxcs.population import action_set, match_set
    from sgxcs.xcs import condition_string

    P = model.population
    c = model.config
    rows = []
    for i in action_set(P.arrays, match_set(P.arrays, x), action):
        rows.append({"cond": condition_string(P.cond[i]), "act": int(P.act[i]),
                     "p": round(float(P.pred[i]), 1), "err": round(float(P.err[i]), 2),
                     "F": round(float(P.fit[i]), 4), "exp": int(P.exp[i]), "num": int(P.num[i]),
                     "subsumer": bool(P.exp[i] > c.theta_sub and P.err[i] < c.epsilon0)},
                    )  # fmt: skip
    rows.sort(key=lambda r: -r["F"])
    return rows


# -- the sweep ------------------------------------------------------------------------------
MUXES = ("mux6", "mux11", "mux20")
#: (label, config, exploit_learning)
MAZES = (("woods2_update", "woods2", "update"), ("woods2_none", "woods2", "none"),
         ("maze4_update", "maze4", "update"), ("maze4_none", "maze4", "none"))  # fmt: skip


def measure(bench_name: str, seed: int, overrides: list[str]) -> dict[str, Any]:
    """One benchmark figure for one seed: explore problems to the 1000-streak (multiplexers)
    or the mean steps of the last 1000 exploit problems (mazes)."""
    if bench_name in MUXES:
        model, _, outcomes, _ = mux_run(bench_name, seed, overrides)
        return {"value": streak(outcomes), "accuracy_last_1000": statistics.fmean(outcomes[-1000:]),
                "macro": model.size()}  # fmt: skip
    from experiments.run.execute import execute

    _, name, learning = next(m for m in MAZES if m[0] == bench_name)
    config = cfg.load(name, list(overrides) + [f'run.exploit_learning="{learning}"'])
    summary = execute(config, seed, None, progress=False)
    h = summary["headline"]
    return {"value": h["mean_steps_last_1000_exploit"],
            "optimal_last_1000": h["optimal_fraction_last_1000_exploit"],
            "macro": h["final_macro"]}  # fmt: skip


#: Median, counting None (never reached) as larger than every number: the one median with never.
median = stats.median_never


def sweep(args: argparse.Namespace) -> int:
    candidates = []
    for item in args.candidate or ["base="]:
        name, _, sets = item.partition("=")
        candidates.append((name, [s for s in sets.split(",") if s]))
    benches = args.benchmarks or list(MUXES) + [m[0] for m in MAZES]
    results: dict[str, Any] = {}
    path = Path(args.json) if args.json else None
    if path is not None and path.exists():
        results = json.loads(path.read_text())  # resume
    for name, sets in candidates:
        for b in benches:
            for seed in args.seeds:
                key = f"{name}|{b}|{seed}"
                if key in results:
                    continue
                t0 = time.perf_counter()
                results[key] = dict(measure(b, seed, sets), sets=sets,
                                    wall_s=round(time.perf_counter() - t0, 1))  # fmt: skip
                print(key, json.dumps(results[key]), flush=True)
                if path is not None:
                    tmp = path.with_suffix(".tmp")
                    tmp.write_text(json.dumps(results, indent=1))
                    tmp.replace(path)
    print(table(results, [c[0] for c in candidates], benches, args.seeds))
    return 0


def _fmt(v: Any) -> str:
    if v is None:
        return "never"
    return f"{v:.3f}" if isinstance(v, float) and v < 100 else f"{v:.0f}"


def table(results: dict[str, Any], names: list[str], benches: list[str], seeds: list[int]) -> str:
    """Candidate x benchmark: median (per-seed values)."""
    lines = ["| candidate | " + " | ".join(benches) + " |", "|---" * (len(benches) + 1) + "|"]
    for name in names:
        cells = []
        for b in benches:
            vals = [results.get(f"{name}|{b}|{s}", {}).get("value", "?") for s in seeds]
            known = [v for v in vals if v != "?"]
            m = _fmt(median(known)) if known else "?"
            per_seed = ", ".join(_fmt(v) if v != "?" else "?" for v in vals)
            cells.append(f"**{m}** ({per_seed})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("diagnose", help="the wrong answers of a multiplexer run, and their rules")
    d.add_argument("config")
    d.add_argument("--seed", type=int, default=1)
    d.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    d.add_argument("--problems", type=int, help="problems (default: the config's)")
    d.add_argument("--watch", type=int, default=5000, help="explore problems followed at the end")
    d.add_argument("--inputs", type=int, default=4, help="wrong inputs shown")
    d.add_argument(
        "--trace",
        type=int,
        default=0,
        metavar="K",
        help="print the population's state every K explore problems",
    )
    d.add_argument("--top", type=int, default=10, help="overgeneral subsumers shown")
    d.add_argument(
        "--errors-after",
        type=int,
        metavar="E",
        help="show [M] at each wrong exploit answer after E explore problems",
    )
    d.set_defaults(func=diagnose)
    m = sub.add_parser("maze", help="the greedy policy at the end of a maze run, cell by cell")
    m.add_argument("config")
    m.add_argument("--seed", type=int, default=1)
    m.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    m.add_argument("--exploit-learning", default="none", choices=["none", "update", "full"])
    m.add_argument("--inputs", type=int, default=6, help="non-optimal cells shown")
    m.set_defaults(func=diagnose_maze)
    s = sub.add_parser("sweep", help="candidate x benchmark medians over seeds")
    s.add_argument("--candidate", action="append", metavar="NAME=SET[,SET...]")
    s.add_argument("--benchmarks", nargs="+", choices=list(MUXES) + [m[0] for m in MAZES])
    s.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    s.add_argument("--json", help="results file (resumed when it exists)")
    s.set_defaults(func=sweep)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
