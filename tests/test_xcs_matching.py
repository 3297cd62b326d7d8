"""GENERATE MATCH SET with covering, the prediction array (with the paper's max-fitness
"confident" prediction), action selection and the reinforcement of one step."""

import numpy as np
import pytest
from xcs_helpers import bits, cl
from xcs_helpers import population as _population

from sgxcs.config import XCSConfig
from sgxcs.cycle import CoverParams, generate_match_set, prediction_array
from sgxcs.ga import ga_params
from sgxcs.population import (
    DONT_CARE,
    Population,
    action_set,
    insert_in_population,
    match_set,
    remove,
)
from sgxcs.random import new_state
from sgxcs.xcs import XCS, parse_condition


def population(rows, n_inputs=4, n_actions=3, capacity=32):
    return _population(rows, n_inputs, n_actions, capacity)


def matches(cond, i, x):
    """Does row i of ``cond`` match x? (written out here, independent of the compiled code)"""
    return all(c == DONT_CARE or c == b for c, b in zip(cond[i], x, strict=True))


COVER = CoverParams(0.5, 10.0, 2.0, 0.01)  # P#, p_I, eps_I, F_I


def cover(p, x, t=7, mna=3, n_actions=3, cover_params=COVER, N=100, seed=0):
    g = ga_params(XCSConfig(N=N), n_actions)
    return generate_match_set(p.arrays, x, t, mna, n_actions, cover_params, g, new_state(seed))


# -- matching ---------------------------------------------------------------------------------


def test_match_set_and_action_set():
    p = population(
        [
            cl(condition="1#0#", action=0),
            cl(condition="0###", action=1),
            cl(condition="####", action=2),
            cl(condition="1#01", action=2),
            cl(condition="1100", action=0),
        ]
    )
    x = bits("1001")
    mset = match_set(p.arrays, x)
    assert mset.tolist() == [0, 2, 3]
    assert action_set(p.arrays, mset, 2).tolist() == [2, 3]
    assert action_set(p.arrays, mset, 1).tolist() == []
    assert matches(p.cond, 4, bits("1100")) and not matches(p.cond, 4, bits("1101"))


@pytest.mark.parametrize("n_inputs", [1, 63, 64, 65, 130])
def test_match_set_agrees_with_the_conditions_at_any_length(n_inputs):
    # conditions are matched through packed 64-bit words: check lengths around word edges,
    # including rows moved by removals
    rng = np.random.default_rng(n_inputs)
    x = rng.integers(0, 2, n_inputs).astype(np.int8)
    p = Population(n_inputs, 2, 64)
    for k in range(60):
        # mostly matching conditions with a few alleles changed, so both outcomes occur
        c = np.where(rng.random(n_inputs) < 0.5, DONT_CARE, x).astype(np.int8)
        if k % 2:
            j = rng.integers(n_inputs)
            c[j] = 1 - x[j]
        p.add(c, k % 2, float(k), 0.0, 0.1)
    for i in (5, 0, 17, 40):
        remove(p.arrays, i)
    expected = [i for i in range(p.n_macro) if matches(p.cond, i, x)]
    assert match_set(p.arrays, x).tolist() == expected
    assert 0 < len(expected) < p.n_macro
    # identical condition and action merge, at any length
    row = expected[0]
    before = int(p.num[row])
    assert (
        insert_in_population(
            p.arrays, p.cond[row].copy(), int(p.act[row]), 0.0, 0.0, 0.1, 1.0, 0, 0.04
        )  # fmt: skip
        == row
    )
    assert int(p.num[row]) == before + 1


# -- covering ---------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_covering_fills_all_actions(seed):
    p = population([cl(condition="0###", action=1)])  # does not match: its action does not count
    x = bits("1011")
    mset = cover(p, x, seed=seed)
    assert p.n_macro == 4
    assert sorted(p.act[1:4].tolist()) == [0, 1, 2]
    assert mset.tolist() == [1, 2, 3]
    for i in range(1, 4):
        assert matches(p.cond, i, x)
        assert (p.pred[i], p.err[i], p.fit[i]) == (10.0, 2.0, 0.01)
        assert (p.exp[i], p.num[i], p.ts[i], p.aset[i]) == (0, 1, 7, 1.0)


@pytest.mark.parametrize("seed", range(5))
def test_covering_adds_only_missing_actions(seed):
    p = population([cl(condition="1###", action=1, numerosity=2)])
    x = bits("1011")
    mset = cover(p, x, seed=seed)
    assert p.n_macro == 3
    assert sorted(p.act[1:3].tolist()) == [0, 2]
    assert mset.tolist() == [0, 1, 2]


@pytest.mark.parametrize("seed", range(5))
def test_covering_stops_at_theta_mna(seed):
    p = population([cl(condition="1###", action=1)])
    mset = cover(p, bits("1011"), mna=2, seed=seed)
    assert p.n_macro == 2
    assert p.act[1] in (0, 2)  # an action missing from [M]
    assert mset.tolist() == [0, 1]
    # already two actions present: nothing to add
    assert cover(p, bits("1011"), mna=2, seed=seed).tolist() == [0, 1]
    assert p.n_macro == 2


def test_covering_with_p_hash_zero_and_one():
    x = bits("1011")
    p = population([])
    cover(p, x, cover_params=CoverParams(0.0, 10.0, 0.0, 0.01))
    assert (p.cond[:3] == x).all()
    p = population([])
    cover(p, x, cover_params=CoverParams(1.0, 10.0, 0.0, 0.01))
    assert (p.cond[:3] == DONT_CARE).all()


def test_covering_respects_N():
    p = population([cl(condition="0###", action=a, numerosity=2) for a in range(3)])
    cover(p, bits("1011"), N=6)
    assert p.n_micro <= 6
    assert p.n_micro == int(p.num[: p.n_macro].sum())
    assert {int(p.act[i]) for i in match_set(p.arrays, bits("1011"))} == {0, 1, 2}


def test_predict_is_a_query_and_act_covers():
    model = XCS(4, 3, XCSConfig(p_init=10.0, epsilon_init=1.0, f_init=0.02), seed=1)
    model.time = 5
    pred = model.predict([1, 0, 1, 1])
    assert pred.support.tolist() == [False, False, False]  # nothing matches, nothing covered
    assert model.size() == 0
    model.act([1, 0, 1, 1], explore=False)  # a decision covers the missing actions
    pred = model.predict([1, 0, 1, 1])
    assert pred.support.tolist() == [True, True, True]
    assert pred.system.tolist() == [10.0, 10.0, 10.0]
    assert model.size() == 3
    assert model.population.ts[:3].tolist() == [5, 5, 5]


# -- prediction array -------------------------------------------------------------------------


ROWS = [
    cl(action=0, prediction=100.0, fitness=0.2, numerosity=1),  # micro-fitness 0.2
    cl(action=0, prediction=400.0, fitness=0.6, numerosity=3),  # macro F highest, micro 0.2
    cl(action=0, prediction=0.0, fitness=0.3, numerosity=1),  # micro-fitness highest, 0.3
    cl(action=2, prediction=50.0, fitness=0.5, numerosity=1),
]


def test_prediction_array_by_hand():
    p = population(ROWS)
    mset = np.arange(4, dtype=np.int64)
    system, confident, support = prediction_array(p.arrays, mset, 3, False)
    # action 0: (100*0.2 + 400*0.6 + 0*0.3) / (0.2 + 0.6 + 0.3) = 260 / 1.1
    assert system[0] == pytest.approx(260 / 1.1, rel=1e-12)
    assert system[2] == pytest.approx(50.0)
    assert system[1] == 0.0
    # confident: prediction of the classifier of highest F
    assert confident[0] == 400.0 and confident[2] == 50.0
    assert support.tolist() == [True, False, True]
    # micro fitness F/num: row 2 (0.3) beats rows 0 and 1 (0.2)
    _, confident, _ = prediction_array(p.arrays, mset, 3, True)
    assert confident[0] == 0.0 and confident[2] == 50.0


def test_prediction_array_only_counts_the_match_set():
    p = population(ROWS)
    system, confident, support = prediction_array(p.arrays, np.array([0, 3]), 3, False)
    assert system[0] == pytest.approx(100.0) and confident[0] == 100.0
    assert support.tolist() == [True, False, True]


@pytest.mark.parametrize(("confident_by", "expected"), [("fitness", 400.0), ("micro_fitness", 0.0)])
def test_xcs_predict_confident(confident_by, expected):
    model = XCS(4, 3, XCSConfig(theta_mna=1, confident_by=confident_by), seed=0)
    for r in ROWS:
        r = dict(r)
        model.population.add(parse_condition("1###", 4), **r)
    # a non-matching classifier of very high fitness is ignored
    model.population.add(parse_condition("0###", 4), 0, 999.0, 0.0, 0.99)
    pred = model.predict(bits("1011"))
    assert model.size() == 5  # nothing covered: theta_mna = 1 is met
    assert pred.system[0] == pytest.approx(260 / 1.1, rel=1e-12)
    assert pred.confident[0] == expected
    assert pred.confident[2] == 50.0
    assert pred.support.tolist() == [True, False, True]


# -- acting and one learning step -------------------------------------------------------------


def test_exploit_picks_best_and_explore_only_supported():
    model = XCS(4, 3, XCSConfig(theta_mna=2), seed=0)
    model.population.add(parse_condition("1###", 4), 0, 100.0, 0.0, 0.5)
    model.population.add(parse_condition("1###", 4), 2, 700.0, 0.0, 0.5)
    x = bits("1011")
    assert {model.act(x, False) for _ in range(20)} == {2}
    assert {model.act(x, True) for _ in range(100)} == {0, 2}


def test_exploit_breaks_ties_at_random():
    model = XCS(4, 3, XCSConfig(theta_mna=3), seed=0)
    for a in range(3):
        model.population.add(parse_condition("####", 4), a, 0.0 if a == 1 else 5.0, 0.0, 0.5)
    assert {model.act(bits("0000"), False) for _ in range(100)} == {0, 2}


def test_learn_multi_step_target_by_hand():
    # gamma 0.71; [A] of s has exp 10 (rate beta 0.2); next state's best prediction is 500
    model = XCS(4, 2, XCSConfig(), seed=0)
    P = model.population
    P.add(parse_condition("0###", 4), 0, 0.0, 0.0, 0.5, experience=10)
    P.add(parse_condition("0###", 4), 1, 0.0, 0.0, 0.5, experience=10)
    P.add(parse_condition("1###", 4), 0, 100.0, 0.0, 1.0)
    P.add(parse_condition("1###", 4), 1, 500.0, 0.0, 1.0)
    model.learn(bits("0000"), 0, 10.0, next_state=bits("1000"), done=False)
    assert P.pred[0] == 0.0 and P.exp[0] == 10  # [A]-1 waits for the next step's [M] and PA
    assert model.act(bits("1000"), explore=False) == 1
    # target = 10 + 0.71 * 500 = 365; p = 0 + 0.2 * 365 = 73; eps from the p before the
    # update (the default error_update) = 0.2 * (365 - 0) = 73
    assert P.pred[0] == pytest.approx(73.0)
    assert P.err[0] == pytest.approx(73.0)
    assert P.exp[:4].tolist() == [11, 10, 0, 0]
    assert P.pred[1] == 0.0
    assert model.time == 1


def test_learn_target_without_experience():
    model = XCS(4, 2, XCSConfig(), seed=0)
    P = model.population
    P.add(parse_condition("0###", 4), 0, 0.0, 0.0, 0.5, experience=0)
    P.add(parse_condition("0###", 4), 1, 0.0, 0.0, 0.5)
    model.learn_target(bits("0000"), 0, 100.0, experience=False)
    assert (P.pred[0], P.exp[0], model.time) == (pytest.approx(20.0), 0, 0)
    model.learn_target(bits("0000"), 0, 100.0)  # experience: exp 1, MAM rate 1
    assert (P.pred[0], P.exp[0]) == (pytest.approx(100.0), 1)
