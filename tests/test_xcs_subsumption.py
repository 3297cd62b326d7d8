"""COULD SUBSUME, IS MORE GENERAL, DOES SUBSUME and DO ACTION SET SUBSUMPTION."""

import numpy as np
import pytest
from xcs_helpers import cl, population

from sgxcs.ga import could_subsume, do_action_set_subsumption, does_subsume, is_more_general_row
from sgxcs.random import new_state
from sgxcs.xcs import condition_string, parse_condition

THETA_SUB, EPS0 = 20.0, 10.0


def contents(p):
    n = p.n_macro
    return sorted((condition_string(p.cond[i]), int(p.act[i]), int(p.num[i])) for i in range(n))


@pytest.mark.parametrize(
    ("exp", "err", "expected"),
    [
        (21, 9.99, True),
        (20, 0.0, False),  # exp must exceed theta_sub strictly
        (21, 10.0, False),  # error must be strictly below epsilon0
        (100, 10.01, False),
        (0, 0.0, False),
    ],
)
def test_could_subsume_thresholds(exp, err, expected):
    p = population([cl(experience=exp, error=err)])
    assert could_subsume(p.arrays, 0, THETA_SUB, EPS0) is expected


@pytest.mark.parametrize(
    ("gen", "spec", "expected"),
    [
        ("1##", "10#", True),
        ("1##", "101", True),
        ("#0#", "10#", True),  # agrees where specific, one more '#'
        ("####", "1#0#", True),
        ("1##", "1##", False),  # same generality is not more general
        ("0##", "10#", False),  # disagrees at a specific allele
        ("##1", "1#0", False),
        ("1###", "#10#", False),  # specific where the other is '#'
        ("1#1", "###", False),
        ("10#", "1##", False),
    ],
)
def test_is_more_general(gen, spec, expected):
    n = len(gen)
    p = population([cl(condition=gen)], n_inputs=n)
    assert is_more_general_row(p.cond, 0, parse_condition(spec, n)) is expected


def test_does_subsume_needs_same_action_experience_and_accuracy():
    p = population(
        [
            cl(condition="1##", action=1, experience=30, error=1.0),
            cl(condition="1##", action=1, experience=30, error=50.0),  # inaccurate
        ]
    )
    spec = parse_condition("10#", 3)
    assert does_subsume(p.arrays, 0, spec, 1, THETA_SUB, EPS0)
    assert not does_subsume(p.arrays, 0, spec, 0, THETA_SUB, EPS0)  # other action
    assert not does_subsume(p.arrays, 1, spec, 1, THETA_SUB, EPS0)
    assert not does_subsume(p.arrays, 0, parse_condition("1##", 3), 1, THETA_SUB, EPS0)


def test_action_set_subsumption_absorbs_into_most_general():
    # input 101, action 0. [A] = rows 0, 1, 2, 3, 5; row 4 is another action.
    p = population(
        [
            cl(condition="10#", experience=30, error=1.0, numerosity=3),  # less general
            cl(condition="#01", numerosity=1),  # '#' where 1## is specific: kept
            cl(condition="1#1", numerosity=1),  # subsumed
            cl(condition="###", experience=5, numerosity=1),  # most general, but inexperienced
            cl(condition="10#", action=1, numerosity=2),  # not in [A]
            cl(condition="1##", experience=30, error=1.0, numerosity=2),  # the subsumer
        ]
    )
    aset = np.array([0, 1, 2, 3, 5], dtype=np.int64)
    removed = do_action_set_subsumption(p.arrays, aset, THETA_SUB, EPS0, new_state(0))
    assert removed == 2
    # 1## absorbs 10# (3) and 1#1 (1): 2 + 3 + 1 = 6; the micro count is unchanged (10)
    assert contents(p) == sorted([("1##", 0, 6), ("#01", 0, 1), ("###", 0, 1), ("10#", 1, 2)])
    assert (p.n_macro, p.n_micro) == (4, 10)
    assert p.n_micro == int(p.num[: p.n_macro].sum())


def test_action_set_subsumption_without_subsumer_changes_nothing():
    p = population(
        [
            cl(condition="1##", experience=20, error=1.0),  # exp not > 20
            cl(condition="10#", experience=30, error=10.0),  # error not < 10
            cl(condition="101"),
        ]
    )
    before = contents(p)
    aset = np.array([0, 1, 2], dtype=np.int64)
    assert do_action_set_subsumption(p.arrays, aset, THETA_SUB, EPS0, new_state(0)) == 0
    assert contents(p) == before


def test_action_set_subsumption_ties_in_generality():
    # two equally general subsumers that cannot subsume each other; either absorbs 101 when it
    # is more general than it, and the other survives; the tie is broken at random
    seen = set()
    for seed in range(16):
        p = population(
            [
                cl(condition="1#1", experience=30, error=1.0),
                cl(condition="10#", experience=30, error=1.0),
                cl(condition="101", numerosity=4),
            ]
        )
        aset = np.array([0, 1, 2], dtype=np.int64)
        assert do_action_set_subsumption(p.arrays, aset, THETA_SUB, EPS0, new_state(seed)) == 1
        c = contents(p)
        assert c in (
            sorted([("1#1", 0, 5), ("10#", 0, 1)]),
            sorted([("1#1", 0, 1), ("10#", 0, 5)]),
        )
        seen.add(tuple(c))
    assert len(seen) == 2
