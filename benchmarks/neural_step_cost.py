"""Per-step cost of every model on the button task, in microseconds, on one CPU thread.

    python benchmarks/neural_step_cost.py [--problems 2000] [--json out.json]

Two tables:

- runs: each bundled config (and a few combinations) run for --problems problems through
  ``experiments.run.loop.iterate`` (learning and test problems alternating, as in the paper):
  wall time per problem and per environment step, everything included (agent, teacher,
  contingency, both models, the environment);
- calls: each model's protocol calls timed alone on button-task inputs (a model first trained by
  a short run, so XCS has a population and the networks have full replay memories): predict,
  act (greedy), learn, learn_target; observe and social_state for the contingencies.

The numbers depend on the machine and on what else runs on it: the load average is printed
beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RUNS: list[tuple[str, str, dict]] = [
    ("xcs", "buttons_xcs", {}),
    ("qtable", "buttons_qtable", {}),
    ("dqn", "buttons_dqn", {}),
    ("sgxcs (reward)", "buttons_sgxcs", {}),
    ("sgxcs (qvalue)", "buttons_sgxcs_qvalue", {}),
    ("sgxcs, learned contingency (qvalue)", "buttons_sgxcs_learned", {}),
    ("xcs + social mlp (qvalue)", "buttons_sgxcs_qvalue", {"social": {"model": "mlp"}}),
    ("dqn + social mlp (reward)", "buttons_dqn_mlp", {}),
    ("dqn + social mlp (qvalue)", "buttons_dqn_mlp_qvalue", {}),
    ("dqn + social xcs (qvalue)", "buttons_dqn_mlp_qvalue",
     {"social": {"model": "xcs", "preset": "najar2015"}}),
]  # fmt: skip


def load_config(name: str, sections: dict, problems: int) -> dict:
    """A bundled config with whole sections replaced and the number of problems set."""
    from experiments.run import config as cfg

    config = cfg.load(name)
    config.update(sections)
    config["run"]["problems"] = problems
    return cfg.resolve(config)


def time_run(name: str, sections: dict, problems: int, seed: int = 0) -> dict:
    from experiments.run.build import build
    from experiments.run.loop import iterate

    config = load_config(name, sections, problems)
    run = build(config, seed)
    steps = 0
    start = time.perf_counter()
    for trial in iterate(run):
        steps += trial.steps
    wall = time.perf_counter() - start
    return {"problems": problems, "steps": steps, "wall_s": wall,
            "us_per_problem": wall / problems * 1e6, "us_per_step": wall / steps * 1e6}  # fmt: skip


def _per_call(f, n: int) -> float:
    for _ in range(min(n, 20)):
        f()
    start = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - start) / n * 1e6


def time_calls(n: int) -> dict:
    """Each protocol call of each model alone, on trained models."""
    from experiments.run.build import build
    from experiments.run.loop import iterate

    out: dict[str, dict[str, float]] = {}
    config = load_config("buttons_dqn_mlp_qvalue", {}, 400)
    run = build(config, 0)
    for _ in iterate(run):  # fill replay memories, the contingency
        pass
    xs = [run.encode_state(np.array([c, s, g])) for c in range(5) for s in range(5)
          for g in range(5)]  # fmt: skip
    signal = run.encode_signal(run.teacher.correct_signal(np.array([0, 0, 0])))
    from sgxcs.contingency import CountContingency

    xcs_config = load_config("buttons_sgxcs_qvalue", {}, 2000)
    xrun = build(xcs_config, 0)
    for _ in iterate(xrun):
        pass
    qconfig = load_config("buttons_qtable", {}, 2000)
    qrun = build(qconfig, 0)
    for _ in iterate(qrun):
        pass
    models = {
        "xcs (task)": (xrun.agent.task_model, xs),
        "xcs (social)": (xrun.agent.social_model, [signal]),
        "qtable": (qrun.agent.task_model, xs),
        "dqn": (run.agent.task_model, xs),
        "social mlp": (run.agent.social_model, [signal]),
    }
    rng = np.random.default_rng(0)
    for name, (m, inputs) in models.items():
        k = iter(range(10**9))

        def x(inputs=inputs, k=k):
            return inputs[next(k) % len(inputs)]

        out[name] = {
            "predict": _per_call(lambda m=m, x=x: m.predict(x()), n),
            "act": _per_call(lambda m=m, x=x: m.act(x(), False), n),
            "learn": _per_call(lambda m=m, x=x: m.learn(x(), int(rng.integers(6)), 0.0, x(),
                                                        False), n),
            "learn_target": _per_call(lambda m=m, x=x: m.learn_target(x(), int(rng.integers(6)),
                                                                      100.0), n),
        }  # fmt: skip
    from neural.contingency import LearnedContingency

    learned = LearnedContingency(len(xs[0]), seed=0)
    counts = CountContingency()
    for c in (learned, counts):
        for s in xs[:50]:
            c.observe(s, signal)
    for name, c in (("counts contingency", counts), ("learned contingency", learned)):
        k = iter(range(10**9))
        out[name] = {
            "observe": _per_call(lambda c=c, k=k: c.observe(xs[next(k) % 50], signal), n),
            "social_state": _per_call(lambda c=c, k=k: c.social_state(xs[next(k) % 125]), n),
        }
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", type=int, default=2000)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--only", nargs="*", help="labels of the runs to time (default all)")
    parser.add_argument("--json")
    a = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    print(f"load average before: {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs)")
    runs = {}
    print(f"\nruns of {a.problems} problems (seed 0)\nmodel\tus/problem\tus/step\tsteps\twall s")
    for label, name, sections in RUNS:  # warm-up: numba's compiled code, torch's first calls
        if not a.only or label in a.only:
            time_run(name, sections, 10)
    for label, name, sections in RUNS:
        if a.only and label not in a.only:
            continue
        r = runs[label] = time_run(name, sections, a.problems)
        print(f"{label}\t{r['us_per_problem']:.0f}\t{r['us_per_step']:.0f}\t{r['steps']}"
              f"\t{r['wall_s']:.1f}", flush=True)  # fmt: skip
    calls = time_calls(a.calls)
    print(f"\nper call, us ({a.calls} calls each)")
    for name, row in calls.items():
        print(f"{name}\t" + "\t".join(f"{k} {v:.0f}" for k, v in row.items()))
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps({"runs": runs, "calls": calls}, indent=1) + "\n")


if __name__ == "__main__":
    main()
