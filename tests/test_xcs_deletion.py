"""DELETION VOTE, DELETE FROM POPULATION and INSERT IN POPULATION (Butz & Wilson 2001)."""

import numpy as np
import pytest
from xcs_helpers import cl, population
from xcs_helpers import idx as rows

from sgxcs.config import XCSConfig
from sgxcs.ga import delete_from_population, deletion_vote, ga_params
from sgxcs.population import insert_in_population
from sgxcs.random import new_state
from sgxcs.xcs import parse_condition


def check_meta(p):
    n = p.n_macro
    assert p.n_micro == int(p.num[:n].sum())
    assert (p.num[:n] >= 1).all()


# -- deletion vote ------------------------------------------------------------------------------


def test_deletion_vote_plain_is_as_times_num():
    p = population([cl(aset=3.5, numerosity=2, fitness=0.002, experience=20)])
    # exp 20 is not > theta_del 20, so even a low fitness leaves the plain vote 3.5 * 2 = 7
    assert deletion_vote(p.arrays, 0, 0.1, 20.0, 0.1) == pytest.approx(7.0)


def test_deletion_vote_raised_for_experienced_unfit():
    p = population([cl(aset=3.5, numerosity=2, fitness=0.002, experience=21)])
    # micro-fitness 0.002 / 2 = 0.001 < delta * mean = 0.1 * 0.1 = 0.01:
    # vote = 3.5 * 2 * mean / micro-fitness = 7 * 0.1 / 0.001 = 700
    assert deletion_vote(p.arrays, 0, 0.1, 20.0, 0.1) == pytest.approx(700.0)


def test_deletion_vote_not_raised_at_the_fitness_boundary():
    # micro-fitness 0.1 / 2 = 0.05 equals delta * mean = 0.5 * 0.1: not strictly below
    p = population([cl(aset=2.0, numerosity=2, fitness=0.1, experience=100)])
    assert deletion_vote(p.arrays, 0, 0.1, 20.0, 0.5) == pytest.approx(4.0)


# -- delete from population ---------------------------------------------------------------------


def g_for(N, **kw):
    return ga_params(XCSConfig(N=N, **kw), 2)


def test_delete_keeps_population_within_N():
    rng = np.random.default_rng(3)
    p = population(
        [
            cl(
                aset=float(rng.uniform(0.5, 5)),
                numerosity=int(rng.integers(1, 4)),
                fitness=float(rng.uniform(0.01, 1)),
                experience=int(rng.integers(0, 50)),
            )
            for _ in range(10)
        ],
    )
    total = p.n_micro
    removed = delete_from_population(p.arrays, g_for(total - 5), new_state(1), rows())
    assert removed == 5
    assert p.n_micro == total - 5
    check_meta(p)


def test_delete_does_nothing_at_or_below_N():
    p = population([cl(numerosity=3), cl(numerosity=2)])
    assert delete_from_population(p.arrays, g_for(5), new_state(1), rows()) == 0
    assert (p.n_macro, p.n_micro) == (2, 5)


def test_delete_decrements_numerosity_before_removing_and_tracks_rows():
    # votes as * num: row 1 is the only one with a vote (as 1, num 3), so it is always chosen
    p = population(
        [
            cl(aset=0.0, prediction=0.0),
            cl(aset=1.0, numerosity=3, prediction=1.0),
            cl(aset=0.0, prediction=2.0),
        ]
    )
    tracked = rows(1, 2, 0)
    # sum num = 5 > N = 4: one micro-classifier of row 1 goes, the row stays
    assert delete_from_population(p.arrays, g_for(4), new_state(0), tracked) == 1
    assert (p.n_macro, p.n_micro, int(p.num[1])) == (3, 4, 2)
    assert tracked.tolist() == [1, 2, 0]
    # N = 2: row 1 loses its last two micro-classifiers and is removed; row 2 moves into row 1
    assert delete_from_population(p.arrays, g_for(2), new_state(0), tracked) == 2
    assert (p.n_macro, p.n_micro) == (2, 2)
    assert p.pred[:2].tolist() == [0.0, 2.0]
    assert tracked.tolist() == [-1, 1, 0]
    check_meta(p)


def test_delete_keeps_a_removed_row_removed():
    # run_ga passes the same row array to two deletions; a -1 must stay -1 (not be taken for
    # the "moved" row when the victim is the last row, which moves nothing).
    p = population([cl(aset=0.0), cl(aset=1.0)])
    tracked = rows(1, 0)
    delete_from_population(p.arrays, g_for(1), new_state(0), tracked)  # removes row 1 (last)
    assert tracked.tolist() == [-1, 0]
    p.add(parse_condition("###", 3), 0, 5.0, 0.0, 0.01, aset=1.0)  # row 1 again, only vote
    p.aset[0] = 0.0
    tracked = np.append(tracked, 1)
    delete_from_population(p.arrays, g_for(1), new_state(0), tracked)  # removes row 1 (last)
    assert tracked.tolist() == [-1, 0, -1]
    assert (p.n_macro, p.n_micro) == (1, 1)


def test_delete_moved_row_is_tracked():
    # row 0 is the only one with a vote; the last row (2) moves into row 0
    p = population(
        [cl(aset=1.0, prediction=0.0), cl(aset=0.0, prediction=1.0), cl(aset=0.0, prediction=2.0)]
    )
    tracked = rows(0, 1, 2)
    delete_from_population(p.arrays, g_for(2), new_state(0), tracked)
    assert tracked.tolist() == [-1, 1, 0]
    assert p.pred[:2].tolist() == [2.0, 1.0]


def test_delete_roulette_follows_the_votes():
    # votes 1 and 3: row 1 should be deleted about 3/4 of the time
    trials = 2000
    rng = new_state(11)
    hits = 0
    for _ in range(trials):
        p = population([cl(aset=1.0, prediction=0.0), cl(aset=3.0, prediction=1.0)])
        delete_from_population(p.arrays, g_for(1), rng, rows())
        hits += p.pred[0] == 0.0  # row 1 went
    assert abs(hits / trials - 0.75) < 0.05


def test_delete_raised_vote_removes_the_unfit_classifier():
    # mean fitness (0.0001 + 0.9999 + 1) / 3 = 2/3; row 0 is experienced with micro-fitness
    # 1e-4 < 0.1 * 2/3: its vote 1 * 1 * (2/3) / 1e-4 ~ 6667 against 1 + 1 for the others
    trials = 200
    rng = new_state(5)
    hits = 0
    for _ in range(trials):
        p = population(
            [
                cl(fitness=1e-4, experience=50),
                cl(fitness=0.9999, experience=50),
                cl(fitness=1.0, experience=50, prediction=1.0),
            ]
        )
        delete_from_population(p.arrays, g_for(2), rng, rows())
        hits += 1e-4 not in p.fit[: p.n_macro]
    assert hits >= trials * 0.98


def test_delete_mean_fitness_is_per_micro_classifier():
    # mean fitness = sum F / sum num = (0.02 + 0.98) / (1 + 9) = 0.1; row 0 (micro-fitness
    # 0.02, experienced) is not below delta * mean = 0.01, so the votes stay as * num: 1 and 9
    # and row 0 goes 1 time in 10. (Per macro-classifier the mean would be 0.5 and row 0's
    # vote 1 * 0.5 / 0.02 = 25: it would go 25 times in 34.)
    trials = 1000
    rng = new_state(9)
    hits = 0
    for _ in range(trials):
        p = population(
            [
                cl(fitness=0.02, experience=50, prediction=1.0),
                cl(fitness=0.98, numerosity=9, experience=50),
            ]
        )
        delete_from_population(p.arrays, g_for(9), rng, rows())
        hits += p.n_macro == 1
    assert abs(hits / trials - 0.1) < 0.04


# -- insert in population -----------------------------------------------------------------------


def test_insert_merges_identical_condition_and_action():
    p = population([cl(condition="01#", action=1, numerosity=2, fitness=0.3, prediction=5.0)])
    c = parse_condition("01#", 3)
    row = insert_in_population(p.arrays, c, 1, 99.0, 9.0, 0.9, 7.0, 42, 0.04)
    assert row == 0
    assert (p.n_macro, p.n_micro, int(p.num[0])) == (1, 3, 3)
    # the merged macro-classifier keeps its own parameters
    assert (p.pred[0], p.fit[0]) == (5.0, 0.3)


def test_insert_appends_otherwise():
    p = population([cl(condition="01#", action=1, numerosity=2)])
    # same condition, other action
    r1 = insert_in_population(p.arrays, parse_condition("01#", 3), 0, 99.0, 9.0, 0.9, 7.0, 42, 0.04)
    # other condition, same action
    r2 = insert_in_population(p.arrays, parse_condition("011", 3), 1, 1.0, 2.0, 0.5, 3.0, 43, 0.04)
    assert (r1, r2) == (1, 2)
    assert (p.n_macro, p.n_micro) == (3, 4)
    assert p.cond[1].tolist() == [0, 1, 2] and p.act[1] == 0
    assert (p.pred[1], p.err[1], p.fit[1], p.aset[1]) == (99.0, 9.0, 0.9, 7.0)
    assert (p.exp[1], p.ts[1], p.num[1]) == (0, 42, 1)
    assert p.cond[2].tolist() == [0, 1, 1] and p.ts[2] == 43
    check_meta(p)
