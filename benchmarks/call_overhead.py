"""What entering and leaving a compiled call costs, and the button task's step: the probes of
issue 16's last round (``benchmarks/README.md``, "Where a button-task step's time goes").

    python benchmarks/call_overhead.py

Each probe is timed by the process's CPU time (the machine may be shared), best of 5. The two
numba probes compare both forms in one process: a call returning a fresh array (boxed through a
call back into Python) against one writing into a buffer and returning its count, and an
``act_step``-shaped call (nothing computed) taking its parameters as three float arrays against
one. The env's step and ``XCS.predict`` time the code they import: run them in two checkouts
(``cd OLD && python /path/to/benchmarks/call_overhead.py``) for a before/after pair.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit


def best_us(fn, calls: int, repeats: int = 5) -> float:
    """The best of ``repeats`` CPU times of ``fn()`` (which makes ``calls`` calls), in µs a call."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best / calls * 1e6


def entry(dispatcher, *args):
    """The compiled code of ``dispatcher`` for ``args``, called without numba's dispatcher (as
    ``sgxcs.cycle._Compiled`` does)."""
    dispatcher(*args)
    return dispatcher.overloads[dispatcher.signatures[0]].entry_point


@njit
def _fresh(a, k):
    return 1, a[:k].copy()


@njit
def _into(a, k, out):
    for j in range(k):
        out[j] = a[j]
    return 1, k


def returned_array(n: int = 200_000) -> tuple[float, float]:
    """(fresh array returned, buffer written + Python's view of it), µs a call."""
    a, out = np.arange(10, dtype=np.int64), np.empty(10, dtype=np.int64)
    fresh, into = entry(_fresh, a, 5), entry(_into, a, 5, out)

    def one():
        for _ in range(n):
            fresh(a, 5)

    def other():
        for _ in range(n):
            _, k = into(a, 5, out)
            out[:k]

    return best_us(one, n), best_us(other, n)


def parameters(n: int = 100_000) -> tuple[float, float]:
    """(``act_step``-shaped call with covering's, the GA's and the update's parameters as three
    arrays, as one), µs a call; the population as the XCS passes it."""
    from sgxcs.config import XCSConfig
    from sgxcs.cycle import cover_from
    from sgxcs.ga import ga_from
    from sgxcs.population import columns
    from sgxcs.update import update_from
    from sgxcs.xcs import XCS

    m = XCS(15, 6, XCSConfig(N=400), seed=0)
    ca, ga, ua = (np.array(v, dtype=np.float64) for v in (m._cover, m._g, m._u))
    prm = np.concatenate([ca, ga, ua])
    at, end = ca.shape[0], ca.shape[0] + ga.shape[0]

    @njit
    def three(T, x, t, mna, ca, ga, ua, rng, explore, prev, prev_x, r, gamma, prev_ga, sub, out):
        P, cover, g, u = columns(T), cover_from(ca), ga_from(ga), update_from(ua)
        return P.meta[0] + x[0] + rng[0] + prev.shape[0] + cover.p_hash + u.beta, g.n_actions

    @njit
    def one(T, x, t, mna, prm, rng, explore, prev, prev_x, r, gamma, prev_ga, sub, out):
        P, cover = columns(T), cover_from(prm)
        g, u = ga_from(prm[at:end]), update_from(prm[end:])
        return P.meta[0] + x[0] + rng[0] + prev.shape[0] + cover.p_hash + u.beta, g.n_actions

    x, none, out = np.zeros(15, np.int8), np.empty(0, np.int64), np.empty(500, np.int64)
    rest = (m.rng, True, none, x, 0.0, 0.7, False, True, out)
    a3 = (m.population.packed, x, 0, 6, ca, ga, ua, *rest)
    a1 = (m.population.packed, x, 0, 6, prm, *rest)
    e3, e1 = entry(three, *a3), entry(one, *a1)

    def run3():
        for _ in range(n):
            e3(*a3)

    def run1():
        for _ in range(n):
            e1(*a1)

    return best_us(run3, n), best_us(run1, n)


def env_step(n: int = 200_000) -> float:
    """µs a step of ``sgxcs/ButtonPress-v0`` (random actions, resets included) through the
    runner's ``Stepper``."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the sgxcs/ envs)
    from experiments.run.stepping import Stepper

    step = Stepper(gym.make("sgxcs/ButtonPress-v0"))
    actions = np.random.default_rng(0).integers(0, 6, n).tolist()

    def run():
        step.reset(seed=0)
        for a in actions:
            _, _, terminated, truncated, _ = step(a)
            if terminated or truncated:
                step.reset()

    run()
    return best_us(run, n)


def predict(n: int = 50_000) -> float:
    """µs an ``XCS.predict`` (15 inputs, 6 actions, N = 400, after 3000 problems)."""
    from sgxcs.config import XCSConfig
    from sgxcs.xcs import XCS

    m = XCS(15, 6, XCSConfig(N=400), seed=0)
    rng = np.random.default_rng(0)
    xs = [rng.integers(0, 2, 15).astype(np.int8) for _ in range(64)]
    for i in range(3000):
        x = xs[i % 64]
        m.learn(x, m.act(x, True), 1000.0 * float(x[0]), None, True)

    def run():
        for i in range(n):
            m.predict(xs[i & 63])

    return best_us(run, n)


def main() -> int:
    sys.path.insert(0, str(Path.cwd()))
    from sgxcs.warm import warm_up

    warm_up()
    import sgxcs

    print(f"sgxcs from {Path(sgxcs.__file__).parent}; CPU time, best of 5")
    fresh, buffered = returned_array()
    print(f"returned (int, fresh array) {fresh:.2f} µs; (int, count) + view {buffered:.2f} µs")
    three, one = parameters()
    print(f"act_step-shaped call, parameters as 3 arrays {three:.2f} µs; as 1 {one:.2f} µs")
    print(f"env step (Stepper, resets included) {env_step():.2f} µs")
    print(f"XCS.predict {predict():.2f} µs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
