"""A fast path of the guided step against the calls it stands in for, in one process: runs of
one config alternate with the path on and off (A B A B ...), each timed by the process's CPU
time, and the paired differences say what the path saves (the machine's drift between two
processes, on a shared VM larger than the effect, falls mostly out of a pair).

    python benchmarks/guided_ab.py buttons_sgxcs_terminal --problems 4000 --pairs 10
    python benchmarks/guided_ab.py buttons_rbxcs --path pair --part feedback

``--path pair``: lines 15-18 through ``sgxcs.guided_learn.learn_pair`` (on) or as
``task.learn`` then ``social.learn`` (off: the agent calls them through one extra function, so
off pays ~0.05 µs a guided step more than the code before the path did). Both give the same
trials (checked: each run's trials are compared with the first's).

``--part step|feedback``: each call of the agent's method is timed too (``perf_counter_ns``;
a span over 1 ms, one the scheduler cut, is left out), the changed part's own cost without the
rest of the run's noise; the timer's cost is in both sides of a pair alike.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


def _separate(task, social, state, action, reward, next_state, done, signal, *, ga=True):
    """Lines 15-18 as the two models' own ``learn`` calls (the path off)."""
    task.learn(state, action, reward, next_state, done, ga=ga)
    social.learn(signal, action, reward, None, True)


#: path: (module, object in it or "", attribute, the attribute's stand-in when the path is off)
PATHS = {
    "pair": ("sgxcs.agent", "", "learn_pair", _separate),
}


#: a span longer than this (ns) was cut by the scheduler: left out of the spans' sum
PREEMPTED_NS = 1_000_000


def _run(config: dict, seed: int, part: str | None = None) -> tuple[float, int, list[str], float]:
    """(CPU s, steps, trials' lines, seconds inside the agent's ``part`` method: each call's
    ``perf_counter_ns`` span, the ones the scheduler cut left out; 0 without ``part``)."""
    from experiments.run.build import build
    from experiments.run.loop import iterate

    run = build(config, seed)
    spent = [0]
    if part is not None:
        method = getattr(run.agent, part)
        clock = time.perf_counter_ns

        def timed(*args, **kwargs):
            t = clock()
            try:
                return method(*args, **kwargs)
            finally:
                d = clock() - t
                if d < PREEMPTED_NS:
                    spent[0] += d

        setattr(run.agent, part, timed)  # the loop binds agent.step / feedback per problem
    start = time.process_time()
    trials = list(iterate(run))
    cpu = time.process_time() - start
    return cpu, sum(t.steps for t in trials), [t.line() for t in trials], spent[0] * 1e-9


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("config", nargs="?", default="buttons_sgxcs_terminal")
    p.add_argument("--path", choices=sorted(PATHS), default="pair")
    p.add_argument("--problems", type=int, default=4000)
    p.add_argument("--pairs", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--part", choices=("step", "feedback"), default=None,
                   help="also time the agent's step or feedback calls alone (their spans)")
    args = p.parse_args(argv)
    if args.problems < 1 or args.pairs < 1:
        p.error(f"--problems {args.problems} / --pairs {args.pairs}: expected >= 1 each")
    sys.path.insert(0, str(Path.cwd()))
    import importlib

    from experiments.run import config as cfg
    from sgxcs.warm import warm_up

    module_name, holder, attr, off = PATHS[args.path]
    module = importlib.import_module(module_name)
    if holder:
        module = getattr(module, holder)
    on = getattr(module, attr)
    warm_up()
    config = cfg.load(args.config, [f"run.problems={args.problems}"])
    _run(cfg.load(args.config, ["run.problems=20"]), args.seed + 1)
    first, diffs, times = None, [], {"on": [], "off": []}
    span_diffs, spans = [], {"on": [], "off": []}
    for i in range(args.pairs):
        pair, span = {}, {}
        for name, fn in (("off", off), ("on", on)) if i % 2 == 0 else (("on", on), ("off", off)):
            setattr(module, attr, fn)
            t, steps, lines, inside = _run(config, args.seed, args.part)
            first = lines if first is None else first
            if lines != first:
                raise SystemExit(f"{args.path} {name}: trials differ from the first run's")
            pair[name], span[name] = t, inside
            times[name].append(t)
            spans[name].append(inside / steps * 1e6)
        setattr(module, attr, on)
        diffs.append((pair["off"] - pair["on"]) / steps * 1e6)
        span_diffs.append((span["off"] - span["on"]) / steps * 1e6)
    print(f"{args.config} --path {args.path}: {args.pairs} pairs of {args.problems} problems "
          f"({steps} steps), CPU s on: median {statistics.median(times['on']):.3f} "
          f"({min(times['on']):.3f}-{max(times['on']):.3f}), off: median "
          f"{statistics.median(times['off']):.3f} ({min(times['off']):.3f}-"
          f"{max(times['off']):.3f}); off - on a step: median {statistics.median(diffs):.2f} µs "
          f"(range {min(diffs):.2f} to {max(diffs):.2f}; on faster in "
          f"{sum(d > 0 for d in diffs)} of {len(diffs)})")  # fmt: skip
    if args.part:
        print(f"  inside agent.{args.part}, µs a step: on median "
              f"{statistics.median(spans['on']):.2f} ({min(spans['on']):.2f}-"
              f"{max(spans['on']):.2f}), off median {statistics.median(spans['off']):.2f} "
              f"({min(spans['off']):.2f}-{max(spans['off']):.2f}); off - on: median "
              f"{statistics.median(span_diffs):.2f} (range {min(span_diffs):.2f} to "
              f"{max(span_diffs):.2f}; on faster in {sum(d > 0 for d in span_diffs)} of "
              f"{len(span_diffs)})")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
