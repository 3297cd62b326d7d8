"""The GA's deletions on F's running sums kept between them: ``insert_summing`` finds the row
``insert_in_population`` finds and forms F's running sums in row order as a fresh serial sum
does; ``deletion`` given the sums a caller kept removes what a fresh DELETE FROM POPULATION
removes; the wheel's bisection picks the row the linear scan picked (and the scan is kept where
a vote is negative or NaN)."""

from __future__ import annotations

import numpy as np
import pytest
from xcs_helpers import cl, population

from sgxcs.config import XCSConfig
from sgxcs.ga import delete_from_population, deletion, ga_params
from sgxcs.population import insert_in_population, insert_summing
from sgxcs.random import new_state, uniform
from sgxcs.rules import parse_condition


def serial_sums(values) -> list[float]:
    """The running sums of ``values`` in order, one float addition at a time from 0.0."""
    out, s = [], 0.0
    for v in values:
        s += float(v)
        out.append(s)
    return out


def columns_of(p):
    n = p.n_macro
    return [p.cond[:n].tolist(), p.act[:n].tolist(), p.num[:n].tolist(), p.fit[:n].tolist(),
            p.uid[:n].tolist(), int(p.n_micro)]  # fmt: skip


def random_population(seed: int, n: int = 50, n_inputs: int = 6):
    g = np.random.default_rng(seed)
    rows = [
        cl(
            condition="".join(g.choice(list("01#"), n_inputs)),
            action=int(g.integers(0, 2)),
            aset=float(g.uniform(0.5, 20)),
            numerosity=int(g.integers(1, 4)),
            fitness=float(g.choice([g.uniform(1e-4, 1), 1e-6])),
            experience=int(g.integers(0, 60)),
        )
        for _ in range(n)
    ]
    return population(rows, n_inputs=n_inputs, capacity=n + 8)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("known", [0, 1, 17, 50])
def test_insert_summing_is_insert_in_population_with_the_serial_sums(seed, known):
    p, q = random_population(seed), random_population(seed)
    n = p.n_macro
    prefix = np.full(p.capacity, np.nan)
    prefix[:known] = serial_sums(p.fit[:known])
    # an existing row's condition and action (merged), then a new one (appended)
    for row, action in ((n // 2, None), (3, 5)):
        child = p.cond[row].copy()
        a = int(p.act[row]) if action is None else action
        got, known = insert_summing(p.arrays, child, a, 10.0, 0.0, 0.01, 1.0, 7, 0.04, prefix,
                                    known)  # fmt: skip
        want = insert_in_population(q.arrays, child, a, 10.0, 0.0, 0.01, 1.0, 7, 0.04)
        assert got == want
        assert columns_of(p) == columns_of(q)
        assert known >= p.n_macro - 1
        assert prefix[:known].tolist() == serial_sums(p.fit[:known])


def test_insert_summing_wider_conditions_leave_the_sums_as_they_were():
    p = population([cl(condition="#" * 70), cl(condition="1" * 70)], n_inputs=70)
    prefix = np.zeros(p.capacity)
    row, known = insert_summing(p.arrays, parse_condition("1" * 70, 70), 0, 1.0, 0.0, 0.01, 1.0,
                                0, 0.04, prefix, 0)  # fmt: skip
    assert (row, known) == (1, 0) and p.num[1] == 2


@pytest.mark.parametrize("seed", range(8))
def test_deletion_with_kept_sums_removes_what_a_fresh_one_removes(seed):
    """Two deletions in a row, the second given the sums the first left (as a GA's second
    child's is), against two fresh DELETE FROM POPULATIONs; a child appended between them."""
    for theta_del, delta in ((20, 0.1), (0, 0.9)):
        p, q = random_population(seed), random_population(seed)
        rng, ref_rng = new_state(seed), new_state(seed)
        g = ga_params(XCSConfig(N=p.n_micro - 4, theta_del=theta_del, delta=delta), 2)
        rows, ref_rows = np.arange(6, dtype=np.int64), np.arange(6, dtype=np.int64)
        sums = np.empty((2, p.capacity))
        removed, known = deletion(p.arrays, g, rng, rows, sums, 0)
        assert removed == delete_from_population(q.arrays, g, ref_rng, ref_rows) == 4
        assert columns_of(p) == columns_of(q) and rows.tolist() == ref_rows.tolist()
        child = parse_condition("10#1#0", 6)
        known = insert_summing(p.arrays, child, 1, 5.0, 0.0, 0.3, 1.0, 0, 0.04, sums[0], known)[1]
        insert_in_population(q.arrays, child, 1, 5.0, 0.0, 0.3, 1.0, 0, 0.04)
        assert deletion(p.arrays, g, rng, rows, sums, known)[0] == 1
        assert delete_from_population(q.arrays, g, ref_rng, ref_rows) == 1
        assert columns_of(p) == columns_of(q) and rows.tolist() == ref_rows.tolist()
        assert rng.tolist() == ref_rng.tolist()


def linear_victim(votes, u) -> int:
    """The roulette as a scan: the first row whose running sum of votes exceeds u * total."""
    running = serial_sums(votes)
    choice = u * running[-1]
    return next((i for i, r in enumerate(running) if r > choice), len(votes) - 1)


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("negative", [False, True])
def test_the_wheel_picks_the_row_the_scan_picks(seed, negative):
    g = np.random.default_rng(seed)
    asets = g.choice([0.0, 0.5, 1.0, 3.0], 12)  # zero votes: runs of equal running sums
    if negative:
        asets[g.integers(0, 12)] = -2.0  # a negative vote: the running sums may fall
    p = population([cl(aset=float(a)) for a in asets], capacity=16)
    rng = new_state(seed)
    victim = linear_victim(asets, uniform(rng.copy()))
    uid = int(p.uid[victim])
    removed, _ = deletion(p.arrays, ga_params(XCSConfig(N=11), 2), rng,
                          np.empty(0, dtype=np.int64), np.empty((2, 16)), 0)  # fmt: skip
    assert removed == 1 and uid not in p.uid[: p.n_macro].tolist()
