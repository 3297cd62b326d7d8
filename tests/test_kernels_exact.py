"""The compiled kernels give exactly the old answers: DELETE FROM POPULATION's roulette on its
running sums, the first identical row of INSERT IN POPULATION, the remembered action set
followed through moves, ``rows_of``; and short runs reproduce, bit for bit, what the code gave
before the kernels were made faster (digests recorded then)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from xcs_helpers import cl, population

from experiments.run import config as run_config
from experiments.run.build import build
from experiments.run.loop import iterate
from sgxcs.config import XCSConfig
from sgxcs.ga import delete_from_population, ga_params
from sgxcs.population import (
    append,
    find_identical,
    follow,
    member_rows,
    remember_set,
    remove,
    rows_of,
)
from sgxcs.random import new_state, uniform
from sgxcs.rules import parse_condition
from sgxcs.xcs import XCS

# -- DELETE FROM POPULATION ----------------------------------------------------------------------


def reference_delete(p, N, theta_del, delta, rng) -> list[int]:
    """Butz & Wilson's DELETE FROM POPULATION as the code had it, in Python: mean fitness, the
    votes, then a roulette summing them again. Returns the victims' uids, in order."""
    victims = []
    while p.n_micro > N:
        n = p.n_macro
        mean = 0.0
        for i in range(n):
            mean += p.fit[i]
        mean /= p.n_micro
        votes = []
        for i in range(n):
            vote = p.aset[i] * p.num[i]
            micro = p.fit[i] / p.num[i]
            if p.exp[i] > theta_del and micro < delta * mean:
                vote = vote * mean / micro
            votes.append(vote)
        total = 0.0
        for v in votes:
            total += v
        choice = uniform(rng) * total
        acc, victim = 0.0, n - 1
        for i, v in enumerate(votes):
            acc += v
            if acc > choice:
                victim = i
                break
        victims.append(int(p.uid[victim]))
        if p.num[victim] > 1:
            p.num[victim] -= 1
            p.meta[1] -= 1
        else:
            remove(p.arrays, victim)
    return victims


def random_population(seed: int, n: int = 60):
    g = np.random.default_rng(seed)
    rows = [
        cl(
            aset=float(g.uniform(0.5, 20)),
            numerosity=int(g.integers(1, 5)),
            fitness=float(g.choice([g.uniform(1e-4, 1), 1e-6])),  # some far below the mean
            experience=int(g.integers(0, 60)),
        )
        for _ in range(n)
    ]
    return population(rows, capacity=n + 4)


def state_of(p):
    n = p.n_macro
    return [p.uid[:n].tolist(), p.num[:n].tolist(), p.fit[:n].tolist(), p.aset[:n].tolist()]


@pytest.mark.parametrize("seed", range(8))
def test_deletion_removes_what_the_cumulative_roulette_removed(seed):
    for theta_del, delta in ((20, 0.1), (0, 0.9)):  # the raised vote rare, then common
        p, q = random_population(seed), random_population(seed)
        N = p.n_micro - 25
        reference_rng, rng = new_state(seed), new_state(seed)
        assert len(reference_delete(q, N, theta_del, delta, reference_rng)) == 25
        g = ga_params(XCSConfig(N=N, theta_del=theta_del, delta=delta), 2)
        assert delete_from_population(p.arrays, g, rng, np.empty(0, dtype=np.int64)) == 25
        assert state_of(p) == state_of(q)
        assert rng.tolist() == reference_rng.tolist()


def test_deletion_by_hand_the_first_row_past_the_draw():
    # votes as * num: 1, 2, 3 (total 6); the draw u * 6 picks the first row whose running sum
    # of votes exceeds it
    p = population([cl(aset=1.0), cl(aset=2.0), cl(aset=3.0)], capacity=8)
    rng = new_state(4)
    u = uniform(rng.copy())
    expected = 0 if u * 6 < 1 else 1 if u * 6 < 3 else 2
    uid = int(p.uid[expected])
    g = ga_params(XCSConfig(N=2, theta_del=20), 2)
    delete_from_population(p.arrays, g, rng, np.empty(0, dtype=np.int64))
    assert uid not in p.uid[: p.n_macro].tolist() and p.n_macro == 2


# -- INSERT IN POPULATION's identical row --------------------------------------------------------


@pytest.mark.parametrize("n_inputs", [3, 64, 70, 130])
def test_find_identical_is_the_first_identical_row(n_inputs):
    g = np.random.default_rng(n_inputs)
    conds = ["".join(g.choice(list("01#"), n_inputs)) for _ in range(6)]
    # row order: c0/a0, c1/a0, c0/a1, c0/a0 again (a duplicate, as covering can make), c2/a1
    rows = [(conds[0], 0), (conds[1], 0), (conds[0], 1), (conds[0], 0), (conds[2], 1)]
    p = population([cl(condition=c, action=a) for c, a in rows], n_inputs=n_inputs)
    P = p.arrays

    def find(text, action):
        return find_identical(P, parse_condition(text, n_inputs), action)

    assert find(conds[0], 0) == 0  # the first of the two
    assert find(conds[0], 1) == 2
    assert find(conds[1], 0) == 1 and find(conds[1], 1) == -1
    assert find(conds[2], 1) == 4
    assert find(conds[3], 0) == -1
    # a condition differing only past the first 64 inputs is another condition
    if n_inputs > 64:
        last = "0" if conds[0][-1] != "0" else "1"
        assert find(conds[0][:-1] + last, 0) == -1
    remove(P, 0)  # the last row (c2/a1) moves to row 0: now the duplicate at 3 is the first
    assert find(conds[0], 0) == 3 and find(conds[2], 1) == 0


# -- the remembered action set, followed through moves -------------------------------------------


def test_member_rows_follow_the_set_through_removals_and_appends():
    g = np.random.default_rng(7)
    p = population([cl(condition="".join(g.choice(list("01#"), 3))) for _ in range(40)],
                   capacity=64)  # fmt: skip
    P = p.arrays
    for _ in range(200):
        n = p.n_macro
        rows = np.sort(g.choice(n, size=int(g.integers(0, min(n, 12))), replace=False))
        uids = p.uid[rows].copy()
        remember_set(P, rows, int(p.meta[2]))
        for _change in range(int(g.integers(0, 6))):  # removals and appends between
            if p.n_macro > 20 and g.random() < 0.6:
                remove(P, int(g.integers(0, p.n_macro)))
            elif p.n_macro < 60:
                append(P, parse_condition("1#0", 3), 0, 0.0, 0.0, 0.1, 1.0, 0, 0, 1, 0.04)
        assert member_rows(P, uids).tolist() == rows_of(P, uids).tolist()
        assert member_rows(P, uids).tolist() == rows_of(P, uids).tolist()  # asked again
        if len(uids) > 1:
            other = uids[::-1].copy()  # another order: not the remembered set, looked up
            assert member_rows(P, other).tolist() == rows_of(P, other).tolist()


def test_a_set_formed_before_moves_is_remembered_where_its_rows_went():
    p = population([cl(condition=c) for c in ("000", "001", "010", "011", "100")])
    P = p.arrays
    version = int(p.meta[2])
    rows = np.array([1, 4], dtype=np.int64)  # "001" and "100", formed at ``version``
    uids = p.uid[rows].copy()
    remove(P, 1)  # "100" (row 4) moves into row 1: the set is now rows 1 ("100") only
    remember_set(P, rows, version)  # remembered after the move, with the rows it was formed at
    assert member_rows(P, uids).tolist() == [1] == rows_of(P, uids).tolist()


def test_follow_refuses_a_version_past_its_log():
    p = population([cl() for _ in range(6)], capacity=6)  # a log of 6 versions
    P = p.arrays
    version = int(p.meta[2])
    rows = np.array([0, 5], dtype=np.int64)
    uids = p.uid[rows].copy()
    remember_set(P, rows, version)
    for _ in range(4):  # 8 changes: more than the log holds
        remove(P, 0)
        append(P, parse_condition("###", 3), 0, 0.0, 0.0, 0.1, 1.0, 0, 0, 1, 0.04)
    kept = rows.copy()
    assert not follow(P.book, int(p.meta[2]), kept, np.empty(0, dtype=np.int64), version)
    assert kept.tolist() == [0, 5]
    assert member_rows(P, uids).tolist() == rows_of(P, uids).tolist() == []


def test_rows_of_finds_the_live_rows_in_row_order():
    p = population([cl() for _ in range(300)], capacity=300)
    P = p.arrays
    g = np.random.default_rng(3)
    for _ in range(50):
        remove(P, int(g.integers(0, p.n_macro)))
    n = p.n_macro
    for size in (0, 1, 5, 40):
        uids = g.choice(400, size=size, replace=False).astype(np.int64)  # some long gone
        wanted = set(uids.tolist())
        assert rows_of(P, uids).tolist() == [i for i in range(n) if int(p.uid[i]) in wanted]
    assert rows_of(P, np.array([-5, 2**40, int(p.uid[7])])).tolist() == [7]


# -- whole runs, bit for bit ----------------------------------------------------------------------

#: sha256 of a short run's trials.csv lines, its XCS populations (every column of the live
#: rows), their random states and sizes, recorded with the code before the kernels changed.
RUNS = {
    ("buttons_xcs", ("run.problems=400", "task.N=300")):
        "b52518bbf116d3de5b8c196bddb13e4e5a5b43aeeb20c049b1ef95a67ae3e91d",
    ("mux6", ("run.problems=1500", "task.do_action_set_subsumption=true",
              "task.ga_subsumers=action_set")):
        "f31ec10352e9f77e75cc0652d90ca94899b9c96c242ffb239a9f70044b3d98da",
    ("mux6", ("run.problems=800", "task.selection=tournament", "task.crossover=two_point",
              "task.mutation=free", "task.self_adaptive_mutation=true")):
        "3c733ec1c9e095b0d2cdaca2734c9f109fe7598e73aac179b94624ae309e6319",
    ("woods2", ("run.problems=300", "task.N=300")):
        "75f39f8d040c238e9afd78d31b5c966c2dedd7d2002ed1053cf6f30add2bfc11",
    ("buttons_sgxcs_terminal", ("run.problems=300", "task.N=300", "social.N=200")):
        "309aeb875f270d2679424b89d763cf0db6dc63ae12c9b77da829664fbcb70472",
}  # fmt: skip

COLUMNS = ("pred", "err", "fit", "aset", "mu", "act", "exp", "ts", "num", "uid")


def run_digest(name: str, overrides: tuple[str, ...], seed: int = 0) -> str:
    run = build(run_config.load(name, list(overrides)), seed)
    h = hashlib.sha256()
    for trial in iterate(run):
        h.update(trial.line().encode())
    for model in (run.agent.task_model, run.agent.social_model):
        if isinstance(model, XCS):
            p = model.population
            n = p.n_macro
            h.update(p.cond[:n].tobytes())
            for column in COLUMNS:
                h.update(getattr(p, column)[:n].tobytes())
            h.update(p.meta[:4].tobytes())
            h.update(model.rng.tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("name, overrides", list(RUNS))
def test_a_short_run_is_what_it_was(name, overrides):
    assert run_digest(name, overrides) == RUNS[name, overrides]
