"""Where a button-task step's time goes: compiled XCS kernels, the env and its wrappers, the
encoders, the teacher, the contingency, the agent's and the models' Python, the run loop.

    python benchmarks/step_profile.py          # the reproduction's five models (XCS, SGXCS,
                                               # RBXCS, SGXCS-terminal, RBXCS-terminal)
    python benchmarks/step_profile.py buttons_sgxcs_terminal --problems 6000 --markdown

Three runs of each config in one process (same config and seed, so the same work): one plain
(the wall time), one with every compiled entry point timed (their share: each call's
``perf_counter`` span, call overhead included), one under cProfile, whose self times split the
rest (the Python) among the parts; cProfile's own cost inflates Python calls, so only the
*shares* of that split are used, scaled to the plain run's Python time. Times are per step
(µs) and in seconds per run. Run it on two checkouts (e.g. ``PYTHONPATH=OLD python
benchmarks/step_profile.py`` from the old checkout) for a before/after table.

``--clock cpu`` (for a machine that other work shares): the runs are timed by the process's CPU
time (``time.process_time``), not the wall clock, so the time the process waits for a core is
left out; the compiled spans (still ``perf_counter``: the CPU clock is a system call of about a
microsecond, as long as a short span) are scaled by their run's CPU time over its wall time.

``--plain N`` (a before/after pair): only the plain run, N times per config in one process after
the warm-up, each run's time (by ``--clock``) and their median; no compiled spans, no cProfile.

``--calls``: only the run under cProfile, its function calls a step (Python's and the compiled
entry points'): a count, the same on any machine, for what a change removes.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

#: (part, predicate on a cProfile entry's (file, function name)), first match wins.
PARTS = (
    ("env (button task + gymnasium wrappers)", lambda f, n: "gymnasium" in f
     or f.endswith(("envs/buttons.py", "envs/_checks.py", "run/stepping.py"))),
    ("encoders", lambda f, n: f.endswith("envs/encoding.py")),
    ("teacher", lambda f, n: f.endswith(("envs/teacher.py", "envs/signals.py"))),
    ("contingency", lambda f, n: f.endswith("sgxcs/contingency.py")),
    ("agent (Algorithm 1's Python)", lambda f, n: f.endswith(("sgxcs/agent.py",
                                                              "sgxcs/protocols.py"))),
    ("XCS's Python (checks, sets)", lambda f, n: f.endswith(("sgxcs/xcs.py", "sgxcs/checks.py",
                                                             "sgxcs/cycle.py", "guided.py",
                                                             "guided_learn.py"))),
    ("run loop, trials, summary", lambda f, n: "experiments/run/" in f),
)
COMPILED = "compiled XCS kernels (numba)"
CLOCKS = ("wall", "cpu")
OTHER = "numpy and the rest"


def _entry_points() -> list:
    """Every compiled entry point the XCS calls past numba's dispatcher."""
    import importlib

    from sgxcs import cycle

    found = [v for v in vars(cycle).values() if isinstance(v, cycle._Compiled)]
    for name in ("sgxcs.guided", "sgxcs.guided_learn"):  # the fused guided step's, if any
        try:
            module = importlib.import_module(name)
        except ImportError:  # a checkout without it
            continue
        found += [v for v in vars(module).values() if isinstance(v, cycle._Compiled)]
    return found


def _run(config: dict, seed: int) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds, steps) of one run."""
    from experiments.run.build import build
    from experiments.run.loop import iterate

    run = build(config, seed)
    start, cpu = time.perf_counter(), time.process_time()
    steps = sum(t.steps for t in iterate(run))
    return time.perf_counter() - start, time.process_time() - cpu, steps


def _timed_compiled(config: dict, seed: int, clock: str = "wall") -> float:
    """The time spent inside compiled entry points during one run (``clock="cpu"``: scaled by
    the run's CPU time over its wall time)."""
    spent = [0.0]
    points = _entry_points()
    saved = [p.call for p in points]
    for p, call in zip(points, saved):
        def timed(*args, call=call):
            t = time.perf_counter()
            try:
                return call(*args)
            finally:
                spent[0] += time.perf_counter() - t

        p.call = timed
    try:
        wall, cpu, _ = _run(config, seed)
    finally:
        for p, call in zip(points, saved):
            p.call = call
    return spent[0] * (cpu / wall if clock == "cpu" and wall > 0 else 1.0)


def _python_shares(config: dict, seed: int) -> dict[str, float]:
    """Each part's share of the Python self time (compiled entry points excluded)."""
    prof = cProfile.Profile()
    prof.enable()
    _run(config, seed)
    prof.disable()
    shares: dict[str, float] = {}
    for (file, _line, name), (_cc, _nc, tottime, _ct, _callers) in pstats.Stats(
        prof
    ).stats.items():  # type: ignore[attr-defined]
        if name.startswith("<built-in method sgxcs."):
            continue  # a compiled entry point: timed by _timed_compiled
        part = next((p for p, match in PARTS if match(file.replace("\\", "/"), name)), OTHER)
        shares[part] = shares.get(part, 0.0) + tottime
    total = sum(shares.values()) or 1.0
    return {k: v / total for k, v in shares.items()}


def profile(name: str, problems: int, seed: int, clock: str = "wall") -> dict:
    from experiments.run import config as cfg
    from sgxcs.warm import warm_up

    warm_up()
    config = cfg.load(name, [f"run.problems={problems}"])
    _run(cfg.load(name, ["run.problems=20"]), seed + 1)  # every routine loaded first
    wall, cpu, steps = _run(config, seed)
    if clock == "cpu":
        wall = cpu  # the run's time is its CPU time (reported in the wall_s field)
    compiled = _timed_compiled(config, seed, clock)
    python = max(wall - compiled, 0.0)
    shares = _python_shares(config, seed)
    parts = {COMPILED: compiled}
    parts.update({p: python * shares.get(p, 0.0) for p, _ in PARTS})
    parts[OTHER] = python * shares.get(OTHER, 0.0)
    return {"config": name, "problems": problems, "steps": steps, "wall_s": wall, "clock": clock,
            "parts": parts}


def plain(name: str, problems: int, seed: int, repeats: int, clock: str = "wall") -> dict:
    """Each of ``repeats`` plain runs' time (the clock's) and its steps."""
    from experiments.run import config as cfg
    from sgxcs.warm import warm_up

    warm_up()
    config = cfg.load(name, [f"run.problems={problems}"])
    _run(cfg.load(name, ["run.problems=20"]), seed + 1)  # every routine loaded first
    times, steps = [], 0
    for _ in range(repeats):
        wall, cpu, steps = _run(config, seed)
        times.append(cpu if clock == "cpu" else wall)
    return {"config": name, "steps": steps, "times": times}


def calls(name: str, problems: int, seed: int) -> dict:
    """Function calls a step of one run under cProfile: all of them, and the compiled entry
    points' (deterministic: the same config and seed make the same calls)."""
    from experiments.run import config as cfg
    from sgxcs.warm import warm_up

    warm_up()
    config = cfg.load(name, [f"run.problems={problems}"])
    _run(cfg.load(name, ["run.problems=20"]), seed + 1)
    prof = cProfile.Profile()
    prof.enable()
    _, _, steps = _run(config, seed)
    prof.disable()
    total = compiled = 0
    for (_file, _line, fn), (_cc, nc, _tt, _ct, _callers) in pstats.Stats(
        prof
    ).stats.items():  # type: ignore[attr-defined]
        total += nc
        if fn.startswith("<built-in method sgxcs."):
            compiled += nc
    return {"config": name, "steps": steps, "calls": total / steps, "compiled": compiled / steps}


def table(results: list[dict]) -> str:
    head = "| part | " + " | ".join(r["config"] for r in results) + " |"
    rule = "|---|" + "---|" * len(results)
    lines = [head, rule]
    names = [COMPILED, *(p for p, _ in PARTS), OTHER]
    for part in names:
        cells = [f"{r['parts'][part] / r['steps'] * 1e6:.1f} µs ({r['parts'][part]:.2f} s)"
                 for r in results]  # fmt: skip
        lines.append(f"| {part} | " + " | ".join(cells) + " |")
    lines.append("| **a step / a run** | " + " | ".join(
        f"**{r['wall_s'] / r['steps'] * 1e6:.1f} µs ({r['wall_s']:.2f} s, {r['steps']} steps)**"
        for r in results) + " |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("configs", nargs="*", default=["buttons_xcs", "buttons_sgxcs",
                                                  "buttons_rbxcs", "buttons_sgxcs_terminal",
                                                  "buttons_rbxcs_terminal"])  # fmt: skip
    p.add_argument("--problems", type=int, default=20000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--markdown", action="store_true", help="print the table only")
    p.add_argument("--clock", choices=CLOCKS, default="wall",
                   help="time runs by the wall clock (default) or by the process's CPU time "
                   "(a machine that other work shares)")  # fmt: skip
    p.add_argument("--plain", type=int, default=0, metavar="N",
                   help="only the plain run, N times per config (a before/after pair)")
    p.add_argument("--calls", action="store_true",
                   help="only the function calls a step, counted under cProfile")
    args = p.parse_args(argv)
    if args.plain < 0 or args.problems < 1:
        p.error(f"--plain {args.plain} / --problems {args.problems}: expected N >= 0, >= 1")
    sys.path.insert(0, str(Path.cwd()))
    if args.calls:
        for c in args.configs:
            r = calls(c, args.problems, args.seed)
            print(f"{c}: {r['calls']:.2f} calls a step, {r['compiled']:.2f} of them compiled "
                  f"entry points ({r['steps']} steps)", flush=True)  # fmt: skip
        return 0
    if args.plain:
        import statistics

        for c in args.configs:
            r = plain(c, args.problems, args.seed, args.plain, args.clock)
            runs = " ".join(f"{t:.3f}" for t in r["times"])
            print(f"{c}: {args.clock} s {runs}; median {statistics.median(r['times']):.3f} s, "
                  f"{statistics.median(r['times']) / r['steps'] * 1e6:.1f} µs a step "
                  f"({r['steps']} steps)", flush=True)  # fmt: skip
        return 0
    results = [profile(c, args.problems, args.seed, args.clock) for c in args.configs]
    if not args.markdown:
        import sgxcs

        print(f"sgxcs from {Path(sgxcs.__file__).parent}, {args.problems} problems, seed "
              f"{args.seed}, {args.clock} clock")  # fmt: skip
    print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
