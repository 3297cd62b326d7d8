"""The measurements behind the neural / qvalue / learned-contingency claims of the README.

    python benchmarks/neural_must_show.py convergence buttons_dqn buttons_dqn_mlp \
        --runs 10 --jobs 2 --out results/must_show --pair buttons_dqn_mlp:buttons_dqn
    python benchmarks/neural_must_show.py rules buttons_sgxcs_qvalue --seed 0
    python benchmarks/neural_must_show.py contingency --runs 10

``convergence`` runs every config for seeds 0..runs-1 (``experiments.run.execute.execute``, results
kept under --out so a rerun reuses them), prints problems to convergence (median, min, max,
number converged; a run that never converged counts as its number of problems) and, for each
``--pair A:B``, the one-sided Mann-Whitney U test "A converges in fewer problems than B" and the
two-sided one. ``rules`` runs one config and prints what its social model predicts for every
signal of the paper's teacher (and, for an XCS social model, its most numerous rules).
``contingency`` measures the learned contingency against the count-based one (agreement along
SGXCS runs on the paper's teacher) and on task states it never saw (held-out states).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _one(args: tuple[str, list[str], int, str]) -> tuple[str, int, int | None, int, float]:
    import torch

    torch.set_num_threads(1)
    from experiments.run import config as cfg
    from experiments.run.execute import execute

    name, overrides, seed, out = args
    config = cfg.load(name, overrides)
    summary = execute(config, seed, Path(out) / config["run"]["name"] / f"seed{seed}",
                      progress=False)  # fmt: skip
    conv = summary["headline"].get("problems_to_convergence")
    return name, seed, conv, config["run"]["problems"], summary["wall_s"]


def cmd_convergence(a: argparse.Namespace) -> None:
    from scipy.stats import mannwhitneyu

    jobs = [(name, a.set, seed, a.out) for name in a.configs for seed in range(a.runs)]
    results: dict[str, list[tuple[int, int | None, int, float]]] = {n: [] for n in a.configs}
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(a.jobs, mp_context=ctx) as pool:
        for name, seed, conv, problems, wall in pool.map(_one, jobs):
            results[name].append((seed, conv, problems, wall))
            print(f"{name} seed {seed}: convergence {conv} ({wall:.0f} s)", flush=True)
    values = {}
    print("\nconfig\tmedian\tmin\tmax\tconverged\tmean wall s\tper run")
    for name, rows in results.items():
        v = np.array([c if c is not None else p for _, c, p, _ in rows], dtype=float)
        values[name] = v
        n_conv = sum(c is not None for _, c, _, _ in rows)
        print(f"{name}\t{np.median(v):.0f}\t{v.min():.0f}\t{v.max():.0f}\t{n_conv}/{len(rows)}"
              f"\t{np.mean([w for *_, w in rows]):.0f}\t{v.astype(int).tolist()}")  # fmt: skip
    for pair in a.pair:
        x, y = pair.split(":")
        less = mannwhitneyu(values[x], values[y], alternative="less")
        both = mannwhitneyu(values[x], values[y], alternative="two-sided")
        print(f"Mann-Whitney U {x} < {y}: U={less.statistic:.1f} p={less.pvalue:.2g} "
              f"(two-sided p={both.pvalue:.2g})")  # fmt: skip
    if a.json:
        Path(a.json).write_text(json.dumps({k: v.tolist() for k, v in values.items()}) + "\n")


def _signals(n_buttons: int):
    from envs import SignalEncoder
    from envs.signals import NOD, SHAKE, Signal

    enc = SignalEncoder(n_buttons)
    for head in (NOD, SHAKE):
        for p in range(n_buttons):
            yield Signal(head, p), enc(Signal(head, p))


def cmd_rules(a: argparse.Namespace) -> None:
    import torch

    torch.set_num_threads(1)
    from experiments.run import config as cfg
    from experiments.run.build import build
    from experiments.run.loop import iterate
    from experiments.run.metrics import convergence_problem

    config = cfg.load(a.config, a.set)
    run = build(config, a.seed)
    trials = [dict(problem=t.problem, mode=t.mode, optimal=t.optimal)
              for t in iterate(run)]  # fmt: skip
    social = run.agent.social_model
    n = run.env.unwrapped.n_buttons
    print(f"{a.config} seed {a.seed}: convergence {convergence_problem(trials, 500)}")
    print("signal\t\tpress\t" + "\t".join(f"gaze{b}" for b in range(n)) + "\tpointed gaze")
    pointed = []
    for sig, x in _signals(n):
        pred = social.predict(x)
        vals = pred.confident if a.confident else pred.system
        pointed.append((sig.head, vals[1 + sig.pointing], np.delete(vals[1:], sig.pointing)))
        print(f"{sig.head} p={sig.pointing}\t" + "\t".join(f"{v:.0f}" for v in vals)
              + f"\t{vals[1 + sig.pointing]:.0f}")  # fmt: skip
    for head in ("nod", "shake"):
        pv = [p for h, p, _ in pointed if h == head]
        ov = np.concatenate([o for h, _, o in pointed if h == head])
        print(f"{head}: gaze at the pointed button {np.mean(pv):.0f} (min {np.min(pv):.0f}, "
              f"max {np.max(pv):.0f}); other gazes {np.mean(ov):.0f}")  # fmt: skip
    rules = getattr(social, "rules", None)
    if rules is not None:
        from sgxcs.xcs import format_rules

        print(format_rules(rules(), limit=a.limit))


def _teacher(seed: int, n_buttons: int = 5):
    import gymnasium as gym

    import envs  # noqa: F401
    from envs import SignalEncoder, TaskStateEncoder, Teacher

    env = gym.make("sgxcs/ButtonPress-v0", n_buttons=n_buttons)
    env.reset(seed=seed)
    return env, Teacher.for_env(env), TaskStateEncoder(n_buttons), SignalEncoder(n_buttons)


def _agreement(seed: int, problems: int, mode: str):
    """An SGXCS run with the learned contingency, a count-based one observing the same pairs:
    how often the two agree where both answer, and how often the learned one is right where
    the count-based one knows nothing."""
    import torch

    torch.set_num_threads(1)
    from experiments.run import config as cfg
    from experiments.run.build import build
    from experiments.run.loop import iterate
    from sgxcs.contingency import CountContingency

    config = cfg.load("buttons_sgxcs_learned",
                      [f"run.problems={problems}", f"agent.social_mode={mode}"])  # fmt: skip
    run = build(config, seed)
    learned, counts = run.agent.contingency, CountContingency()
    tally = dict(both=0, agree=0, only_learned=0, only_learned_right=0, only_counts=0,
                 late_both=0, late_agree=0)  # fmt: skip

    class Shadow:
        def observe(self, s, signal):
            learned.observe(s, signal)
            counts.observe(s, signal)

        def social_state(self, s):
            x, y = learned.social_state(s), counts.social_state(s)
            late = learned.observations > 1000
            if x is not None and y is not None:
                same = bool(np.array_equal(x, y))
                tally["both"] += 1
                tally["agree"] += same
                tally["late_both"] += late
                tally["late_agree"] += same and late
            elif x is not None:
                right = run.encode_signal(run.teacher.correct_signal(run.encode_state.decode(s)))
                tally["only_learned"] += 1
                tally["only_learned_right"] += bool(np.array_equal(x, right))
            elif y is not None:
                tally["only_counts"] += 1
            return x

        def knows(self, s):
            return self.social_state(s) is not None

    run.agent.contingency = Shadow()
    for _ in iterate(run):
        pass
    return tally


def _held_out(seed: int, n_train: int, observations: int):
    """Train a learned contingency on the paper's teacher's signals for ``n_train`` of the 25
    reachable task states; ask it about the other ones."""
    import torch

    torch.set_num_threads(1)
    from neural.contingency import LearnedContingency

    env, teacher, enc_s, enc_sig = _teacher(seed)
    n = env.unwrapped.n_buttons
    colours, shapes = env.unwrapped.colours, env.unwrapped.shapes
    states = [(colours[t], shapes[t], g) for t in range(n) for g in range(n)]
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(states))
    train = [states[i] for i in order[:n_train]]
    test = [states[i] for i in order[n_train:]]
    model = LearnedContingency(3 * n, seed=seed)
    for k in rng.integers(len(train), size=observations):
        obs = np.array(train[k])
        model.observe(enc_s(obs), enc_sig(teacher.correct_signal(obs)))
    out = dict(seen=0, seen_right=0, unseen=len(test), answered=0, right=0, head_right=0,
               pointing_right=0)  # fmt: skip
    for obs in train:
        ans = model.social_state(enc_s(np.array(obs)))
        out["seen"] += 1
        right = enc_sig(teacher.correct_signal(np.array(obs)))
        out["seen_right"] += ans is not None and bool(np.array_equal(ans, right))
    for obs in test:
        ans = model.social_state(enc_s(np.array(obs)))
        if ans is None:
            continue
        right = enc_sig(teacher.correct_signal(np.array(obs)))
        out["answered"] += 1
        out["right"] += bool(np.array_equal(ans, right))
        out["head_right"] += bool(np.array_equal(ans[:2], right[:2]))
        out["pointing_right"] += bool(np.array_equal(ans[2:], right[2:]))
    return out


def _sum(rows):
    return {k: sum(r[k] for r in rows) for k in rows[0]}


def cmd_contingency(a: argparse.Namespace) -> None:
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(a.jobs, mp_context=ctx) as pool:
        runs = list(pool.map(_agreement, range(a.runs), [a.problems] * a.runs,
                             [a.mode] * a.runs))  # fmt: skip
        held = {k: list(pool.map(_held_out, range(a.runs), [k] * a.runs,
                                 [a.observations] * a.runs))
                for k in a.train}  # fmt: skip
    t = _sum(runs)
    print(
        f"SGXCS ({a.mode} mode) with the learned contingency, {a.runs} runs x {a.problems} "
        "problems, a count-based contingency observing the same pairs:"
    )
    print(
        f"  both answer: {t['both']} queries, agree {t['agree'] / t['both']:.4f}; after the "
        f"first 1000 observations: {t['late_agree'] / max(t['late_both'], 1):.4f} of "
        f"{t['late_both']}"
    )
    print(
        f"  only the learned one answers (a task state not yet observed): {t['only_learned']}"
        f" queries, right {t['only_learned_right'] / max(t['only_learned'], 1):.3f}"
    )
    print(f"  only the count-based one answers: {t['only_counts']}")
    print(
        f"held-out task states (the paper's teacher, {a.observations} observations of the "
        f"training states, {a.runs} layouts/splits):"
    )
    for k, rows in held.items():
        s = _sum(rows)
        ans = max(s["answered"], 1)
        print(f"  {k} of 25 states seen: seen states right {s['seen_right'] / s['seen']:.3f}; "
              f"unseen {s['unseen']}: answered {s['answered'] / max(s['unseen'], 1):.3f}, "
              f"right {s['right'] / ans:.3f} of answers (head {s['head_right'] / ans:.3f}, "
              f"pointing {s['pointing_right'] / ans:.3f})")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("convergence")
    p.add_argument("configs", nargs="+")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", default="results/must_show")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--pair", action="append", default=[], metavar="A:B")
    p.add_argument("--json")
    p.set_defaults(func=cmd_convergence)
    p = sub.add_parser("rules")
    p.add_argument("config")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--limit", type=int, default=20)
    p.add_argument("--confident", action="store_true", help="show the confident prediction")
    p.set_defaults(func=cmd_rules)
    p = sub.add_parser("contingency")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--problems", type=int, default=3000)
    p.add_argument("--mode", default="qvalue")
    p.add_argument("--train", type=int, nargs="+", default=[10, 15, 20])
    p.add_argument("--observations", type=int, default=2000)
    p.set_defaults(func=cmd_contingency)
    a = parser.parse_args(argv)
    a.func(a)


if __name__ == "__main__":
    main()
