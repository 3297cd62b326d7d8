"""``sgxcs bench --learning``: how well sgxcs and xcsf learn, side by side, on the same problems,
seeds and protocol.

For every benchmark config (mux6, mux11, mux20, woods2, maze4; mux37, maze5, maze6 with
``--long``), every seed and every exploit-learning protocol, both systems run the raw loops of
``sgxcs bench`` (``experiments.bench``) on the problems the bundled config's env draws for that
seed (the problems of ``sgxcs run CONFIG --seed S``), with the config's N and length, explore and
exploit problems alternating, explore first. Explore problems act at random and learn (update,
subsumption, GA / EA) in both systems. Exploit problems act greedily and, by protocol
(``run.exploit_learning``):

- ``none``: learn nothing (Wilson 1995; the multiplexer configs' protocol);
- ``update``: [A] is updated (with action set subsumption) but the GA does not run: sgxcs's
  ``learn(..., ga=False)``; xcsf's own exploit trials, whose ``xcs_rl_update`` runs the EA only
  when ``explore`` is set (xcsf 1.5.0, ``xcs_rl.c``) (the maze configs' protocol);
- ``full``: the GA runs too (xcsf: an explore step with P_explore 0, see ``xcsf_greedy_ea``).

Figures, per seed and as medians over the seeds: for multiplexers, the explore problems done when
the last ``window`` (1000) exploit problems were first all correct ("never" if they never were),
the accuracy of the last ``window`` exploit problems and the final macro-classifiers / N; for
mazes, the mean steps of the last ``window`` exploit problems and the fraction of them that took
the fewest possible steps. Every row is written to the JSON file as it is produced; a rerun with
the same settings and the same source code reuses the rows already there.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from experiments import bench
from experiments.analysis import stats
from experiments.bench.tables import text_table
from experiments.run.config import EXPLOIT_LEARNING
from experiments.run.metrics import BENCHMARK_WINDOW, first_streak
from sgxcs.files import write_text_atomic

#: The benchmark configs compared by default, and the long ones ``--long`` adds.
DEFAULT = ("mux6", "mux11", "mux20", "woods2", "maze4")
LONG = ("mux37", "maze5", "maze6")
SYSTEMS = ("sgxcs", "xcsf")
#: Exploit problems over which the figures are taken (Butz & Wilson's, xcsf's).
WINDOW = BENCHMARK_WINDOW
DEFAULT_JSON = Path("results") / "bench" / "learning.json"
#: The figures of each kind of problem: (key, label, higher is better).
FIGURES: dict[str, tuple[tuple[str, str], ...]] = {
    "mux": (
        ("explore_to_all_correct", "explore problems until {w} exploit in a row correct"),
        ("accuracy_last", "last-{w} exploit accuracy"),
        ("macro_over_N", "final macro / N"),
    ),
    "maze": (
        ("mean_steps_last", "last-{w} exploit mean steps"),
        ("optimal_fraction_last", "last-{w} exploit optimal fraction"),
    ),
}


def json_default(x: Any) -> Any:
    """numpy scalars as JSON numbers (``json.dump``'s ``default``)."""
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def streak(outcomes: Iterable[float], window: int = WINDOW) -> int | None:
    """Explore problems done when the last ``window`` exploit problems were first all correct
    (explore and exploit alternate, explore first: the j-th exploit problem comes after j
    explores, so it is the run's one streak, ``metrics.first_streak``); None when never."""
    return first_streak(outcomes, window)


#: The median of the seeds' figures, "never" (None) ranking last: the one median with never.
median = stats.median_never


def config_for(problem: bench.Problem, mode: str, n_problems: int) -> dict[str, Any]:
    """The bundled config with the problem's length and N and the exploit protocol ``mode``:
    what ``sgxcs run`` would run for it."""
    from experiments.run import config as cfg

    return cfg.load(problem.config, [f"run.problems={n_problems}", f"task.N={problem.N}",
                                     f'run.exploit_learning="{mode}"'])  # fmt: skip


def fingerprint(config: dict[str, Any], extra: dict[str, Any]) -> str:
    """A hash of what decides a row: the config, the xcsf parameters and version, and the source
    of the sgxcs, envs and experiments packages (any code change invalidates stored rows)."""
    import envs
    import sgxcs

    h = hashlib.sha256(json.dumps([config, extra], sort_keys=True, default=str).encode())
    for package in (sgxcs, envs, sys.modules[__package__]):
        root = Path(package.__file__).parent
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def figures(kind: str, loop: bench.Loop, N: int, window: int) -> dict[str, Any]:
    """The figures of one run (see the module docstring)."""
    last = loop.exploit_outcome[-window:]
    if kind == "mux":
        return {
            "explore_to_all_correct": streak(loop.exploit_outcome, window),
            "accuracy_last": statistics.fmean(last) if last else None,
            "macro_over_N": loop.macro / N,
        }
    opt = loop.exploit_optimal[-window:]
    return {
        "mean_steps_last": statistics.fmean(last) if last else None,
        "optimal_fraction_last": statistics.fmean(opt) if opt else None,
    }


def measure_seed(
    problem: bench.Problem,
    mode: str,
    seed: int,
    n_explore: int,
    window: int,
    systems: list[str],
    done: Callable[[str, str], dict[str, Any] | None] = lambda system, fp: None,
    log: Callable[[str], None] = lambda s: None,
) -> Iterable[dict[str, Any]]:
    """Yield the row of each system for one problem, protocol and seed. ``done(system, fp)``
    returns a stored row to reuse instead of running it again."""
    n = 2 * n_explore
    config = config_for(problem, mode, n)
    n_inputs = int(bench.make_env(config).observation_space.shape[0])
    n_actions = 2 if problem.kind == "mux" else 8
    task = None
    for system in systems:
        params: dict[str, Any] = {}
        if system == "xcsf":
            xcs_config = bench.sgxcs_model(config, n_inputs, n_actions, seed).config
            params = bench.xcsf_params(xcs_config, seed, problem.kind == "mux")
        fp = fingerprint(config, {"system": system, "params": params, "window": window,
                                  "xcsf": bench.xcsf_version() if system == "xcsf" else None})
        stored = done(system, fp)
        if stored is not None:
            log(f"  {problem.name} {mode} seed {seed} {system}: stored")
            yield stored
            continue
        if task is None:  # the same problems for both systems
            task = (bench.mux_task(config, n, seed) if problem.kind == "mux"
                    else bench.maze_task(config, n, seed))  # fmt: skip
        log(f"  {problem.name} {mode} seed {seed} {system}: {n} problems")
        start = time.perf_counter()
        if system == "sgxcs":
            model = bench.sgxcs_model(config, n_inputs, n_actions, seed)
            loop_fn = bench.sgxcs_mux if problem.kind == "mux" else bench.sgxcs_maze
        else:
            model = bench.xcsf_model(params, n_inputs, n_actions)
            loop_fn = bench.xcsf_mux if problem.kind == "mux" else bench.xcsf_maze
        loop = loop_fn(model, task, n, mode)
        yield {
            "problem": problem.name, "exploit_learning": mode, "seed": seed, "system": system,
            "N": problem.N, "explore_problems": n_explore, "window": window, "fingerprint": fp,
            "wall_s": round(time.perf_counter() - start, 3), "macro": loop.macro,
            "micro": loop.micro, **figures(problem.kind, loop, problem.N, window),
        }  # fmt: skip


# -- the table --------------------------------------------------------------------------------
def summarize(rows: list[dict[str, Any]], problems: dict[str, bench.Problem]) -> list[dict]:
    """Per problem, protocol, figure and system: the per-seed values and their median."""
    out = []
    keys: list[tuple[str, str]] = []
    for r in rows:
        k = (r["problem"], r["exploit_learning"])
        if k not in keys:
            keys.append(k)
    for name, mode in keys:
        mine = [r for r in rows if r["problem"] == name and r["exploit_learning"] == mode]
        p = problems[name]
        window = mine[0]["window"]
        for key, label in FIGURES[p.kind]:
            entry: dict[str, Any] = {"problem": name, "exploit_learning": mode, "N": p.N,
                                     "explore_problems": mine[0]["explore_problems"],
                                     "figure": key, "label": label.format(w=window)}  # fmt: skip
            for system in SYSTEMS:
                rs = sorted((r for r in mine if r["system"] == system), key=lambda r: r["seed"])
                if rs:
                    values = [r[key] for r in rs]
                    entry[system] = {"median": median(values), "seeds": [r["seed"] for r in rs],
                                     "values": values}  # fmt: skip
            out.append(entry)
    return out


def _fmt(key: str, v: float | None) -> str:
    if v is None:
        return "never" if key == "explore_to_all_correct" else "-"
    if key == "explore_to_all_correct":
        return f"{v:.0f}" if float(v).is_integer() else f"{v:.1f}"
    return f"{v:.3f}"


def table_rows(summary: list[dict[str, Any]], has_xcsf: bool) -> list[list[str]]:
    head = ["problem", "exploit learning", "figure", "sgxcs median", "sgxcs per seed"]
    if has_xcsf:
        head += ["xcsf median", "xcsf per seed"]
    rows = [head]
    for e in summary:
        row = [f"{e['problem']} (N {e['N']}, {e['explore_problems']} explore)",
               e["exploit_learning"], e["label"]]  # fmt: skip
        for system in SYSTEMS[: 2 if has_xcsf else 1]:
            s = e.get(system)
            row += ([_fmt(e["figure"], s["median"]),
                     ", ".join(_fmt(e["figure"], v) for v in s["values"])]
                    if s else ["-", "-"])  # fmt: skip
        rows.append(row)
    return rows


def markdown(summary: list[dict[str, Any]], has_xcsf: bool, header: str) -> str:
    """The comparison as a Markdown table (for the README)."""
    rows = table_rows(summary, has_xcsf)
    lines = [header, ""] if header else []
    lines.append("| " + " | ".join(rows[0]) + " |")
    lines.append("|" + "|".join("---" for _ in rows[0]) + "|")
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(lines) + "\n"


# -- the command ------------------------------------------------------------------------------
def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``sgxcs bench --learning`` (the speed bench's parser holds them)."""
    g = p.add_argument_group(
        "learning comparison (--learning)",
        "--only (any of " + ", ".join(DEFAULT + LONG) + "), --problems (explore problems; "
        "default: the config's), --json (default " + str(DEFAULT_JSON) + "), --no-xcsf and "
        "--quiet apply too",
    )
    g.add_argument("--learning", action="store_true",
                   help="compare how sgxcs and xcsf learn (same problems, seeds and protocol) "
                        f"instead of timing them: {', '.join(DEFAULT)} (+ {', '.join(LONG)} "
                        "with --long)")  # fmt: skip
    g.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5], metavar="S",
                   help="seeds (default 1 2 3 4 5)")  # fmt: skip
    g.add_argument("--exploit-learning", nargs="+", default=["config", "none"], metavar="MODE",
                   help="what exploit problems learn: none, update, full, or config (each "
                        "config's own: none for multiplexers, update for mazes); each mode runs "
                        "in turn (default: config none, i.e. none for multiplexers, update and "
                        "none for mazes)")  # fmt: skip
    g.add_argument("--window", type=int, default=WINDOW,
                   help=f"exploit problems the figures are taken over (default {WINDOW})")
    g.add_argument("--long", action="store_true", help=f"add {', '.join(LONG)}")
    g.add_argument("--markdown", metavar="FILE", help="write the table as Markdown to FILE")
    g.add_argument("--fresh", action="store_true",
                   help="rerun every row, even those the JSON file already holds")


def parse_problems(only: list[str] | None, long: bool) -> list[str]:
    known = DEFAULT + LONG
    if not only:
        return list(DEFAULT + (LONG if long else ()))
    names = [n.strip() for v in only for n in v.split(",") if n.strip()]
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"--only {unknown}: unknown problem; expected some of {list(known)}")
    return names


def modes_of(values: list[str], config_mode: str) -> list[str]:
    bad = [v for v in values if v not in (*EXPLOIT_LEARNING, "config")]
    if bad:
        raise ValueError(f"--exploit-learning {bad}: expected some of "
                         f"{[*EXPLOIT_LEARNING, 'config']}")  # fmt: skip
    out: list[str] = []
    for v in values:
        m = config_mode if v == "config" else v
        if m not in out:
            out.append(m)
    return out


def load_rows(path: Path) -> list[dict[str, Any]]:
    """The rows a previous run stored in ``path`` (none when it is missing), each checked
    (``check_row``): an unreadable file or a damaged row is refused naming the file, the row and
    the field, before any work (``--fresh`` reruns every row and replaces the file)."""
    from sgxcs.validate import read_json

    if not path.exists():
        return []
    hint = "; rerun with --fresh to replace it"
    try:
        data = read_json(path, "bench --learning file")
    except ValueError as e:
        raise ValueError(f"{e}{hint}") from None
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise ValueError(f"{path}: not a bench --learning file (expected a table of rows){hint}")
    for i, row in enumerate(data["rows"]):
        try:
            check_row(row)
        except ValueError as e:
            raise ValueError(f"{path}: rows[{i}]: {e}{hint}") from None
    return data["rows"]


#: A stored row's fields besides its figures: name -> (type, minimum) (None: no minimum).
ROW_FIELDS: dict[str, tuple[type, float | None]] = {
    "problem": (str, None), "exploit_learning": (str, None), "system": (str, None),
    "fingerprint": (str, None), "seed": (int, 0), "N": (int, 1), "explore_problems": (int, 1),
    "window": (int, 1), "macro": (int, 0), "micro": (int, 0), "wall_s": (float, 0.0),
}  # fmt: skip


def check_row(row: Any) -> None:
    """Refuse a stored row that the table could not be made from, naming the field: a field
    missing or of another type, a problem, protocol or system not known, a figure that is
    neither None nor a finite number in its range (fractions in [0, 1], counts >= 0)."""
    from sgxcs.checks import COUNT_LIMIT, is_real, shown

    if not isinstance(row, dict):
        raise ValueError(f"{shown(row)}: expected a table of fields")
    for key, (kind, low) in ROW_FIELDS.items():
        if key not in row:
            raise ValueError(f"no field {key!r}")
        v = row[key]
        ok = isinstance(v, str) if kind is str else is_real(v) and (
            kind is float or (isinstance(v, int) and not isinstance(v, bool))
        )  # fmt: skip
        if not ok or (low is not None and not low <= v <= COUNT_LIMIT):
            name = "an integer" if kind is int else "a number"
            expected = "text" if kind is str else f"{name} in {low:g}..2**53"
            raise ValueError(f"{key}={shown(v)}: expected {expected}")
    for key, known in (("problem", DEFAULT + LONG), ("exploit_learning", EXPLOIT_LEARNING),
                       ("system", SYSTEMS)):  # fmt: skip
        if row[key] not in known:
            raise ValueError(f"{key}={shown(row[key])}: expected one of {list(known)}")
    kind = bench.problem_from_config(row["problem"]).kind
    for key, _ in FIGURES[kind]:
        if key not in row:
            raise ValueError(f"no field {key!r}")
        v = row[key]
        high = 1.0 if key in ("accuracy_last", "optimal_fraction_last") else COUNT_LIMIT
        if v is not None and not (is_real(v) and 0 <= v <= high):
            raise ValueError(f"{key}={shown(v)}: expected null or a number in 0..{high:g}")


def run(args: argparse.Namespace) -> int:
    """``sgxcs bench --learning``."""
    from experiments.run import config as cfg
    from experiments.run.folder import check_output_file

    names = parse_problems(args.only, args.long)
    if args.problems is not None and args.problems < 1:
        raise ValueError(f"--problems {args.problems}: expected a positive number")
    if args.window < 1:
        raise ValueError(f"--window {args.window}: expected a positive number")
    if args.repeat != 1 or args.no_run:
        raise ValueError("--repeat / --no-run time the speed bench; --learning takes neither")
    if args.seed != 0:
        raise ValueError(f"--seed {args.seed}: --learning takes --seeds S [S ...]")
    seeds = list(dict.fromkeys(args.seeds))
    log = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    systems = ["sgxcs"]
    if not args.no_xcsf:
        if bench.xcsf_version() is None:
            log("xcsf is not installed (pip install 'sgxcs[bench]'): sgxcs alone")
        else:
            systems.append("xcsf")
    problems = {n: bench.problem_from_config(n) for n in names}
    plan = [(n, m) for n in names
            for m in modes_of(args.exploit_learning, cfg.load(n)["run"]["exploit_learning"])]
    path = Path(args.json) if args.json else DEFAULT_JSON
    check_output_file(path, "--json")  # refused now, not after the work
    if args.markdown:
        check_output_file(Path(args.markdown), "--markdown")
    stored = [] if args.fresh else load_rows(path)
    report: dict[str, Any] = {"machine": bench.machine(), "protocol": __doc__.split("\n\n")[1],
                              "seeds": seeds, "window": args.window, "rows": []}  # fmt: skip
    rows: list[dict[str, Any]] = report["rows"]

    def save() -> None:
        report["summary"] = summarize(rows, problems)
        write_text_atomic(path, json.dumps(report, indent=1, default=json_default) + "\n")

    for name, mode in plan:
        p = problems[name]
        n_explore = args.problems if args.problems is not None else p.explore
        log(f"{name}: N={p.N}, {n_explore} explore + {n_explore} exploit problems, "
            f"exploit learning {mode}, seeds {seeds}")  # fmt: skip
        for seed in seeds:
            def done(system: str, fp: str, name=name, mode=mode, seed=seed, n=n_explore):
                for r in stored:
                    if (r.get("problem"), r.get("exploit_learning"), r.get("seed"),
                            r.get("system"), r.get("explore_problems"), r.get("window"),
                            r.get("fingerprint")) == (name, mode, seed, system, n, args.window,
                                                      fp):  # fmt: skip
                        return r
                return None

            for row in measure_seed(p, mode, seed, n_explore, args.window, systems, done, log):
                rows.append(row)
                save()
    save()
    has_xcsf = "xcsf" in systems
    m = report["machine"]
    header = (f"sgxcs {m['sgxcs']} | xcsf {m['xcsf'] or 'not installed'} | seeds "
              f"{' '.join(map(str, seeds))} | medians over the seeds (\"never\" counts as the "
              f"largest)")  # fmt: skip
    print(header)
    print(text_table(table_rows(report["summary"], has_xcsf)))
    print(f"wrote {path}")
    if args.markdown:
        md = Path(args.markdown)
        write_text_atomic(md, markdown(report["summary"], has_xcsf, header))
        print(f"wrote {md}")
    return 0
