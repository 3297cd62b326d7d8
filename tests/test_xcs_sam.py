"""Self-adaptive mutation (``self_adaptive_mutation``, xcsf's log-normal SAM): each classifier's
own μ, inherited and adapted by its GA children, saved with the model; off, nothing changes."""

import json
import math

import numpy as np
import pytest
from xcs_helpers import bits, cl, idx, population

from sgxcs.config import XCSConfig
from sgxcs.ga import MU_MIN, adapt_rate, ga_params, initial_rate, run_ga
from sgxcs.random import new_state, normal, uniform
from sgxcs.xcs import XCS, condition_string


def test_normal_draws_are_standard_normal():
    s = new_state(3)
    z = np.array([normal(s) for _ in range(20000)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03


def test_adapt_rate_is_log_normal_and_clamped():
    s, copy = new_state(5), new_state(5)
    assert adapt_rate(0.3, s) == pytest.approx(0.3 * math.exp(normal(copy)))
    s = new_state(1)
    rates = [adapt_rate(mu, s) for mu in (1.0, 0.9, MU_MIN, 1e-4) for _ in range(200)]
    assert min(rates) == MU_MIN and max(rates) == 1.0  # both bounds reached, never passed


def test_covering_rate_is_the_configs_unless_self_adaptive():
    fixed = ga_params(XCSConfig(mu=0.07), 2)
    s = new_state(2)
    before = s.copy()
    assert initial_rate(fixed, s) == 0.07
    assert np.array_equal(s, before)  # draws nothing: default runs are unchanged
    sam = ga_params(XCSConfig(self_adaptive_mutation=True), 2)
    copy = new_state(2)
    assert initial_rate(sam, s) == pytest.approx(MU_MIN + (1 - MU_MIN) * uniform(copy))


def test_children_inherit_and_adapt_their_parents_rate_by_hand():
    # one parent of μ 0.3, no crossover, no action mutation: the draws are two roulette
    # selections, the crossover test, then per child N(0, 1) and one uniform per allele
    p = population([cl(condition="1#0", fitness=0.5, mutation_rate=0.3)])
    g = ga_params(XCSConfig(N=100, chi=0.0, mutate_action=False, self_adaptive_mutation=True), 2)
    x = bits("110")
    rng, replay = new_state(11), new_state(11)
    assert run_ga(p.arrays, idx(0), x, 30, g, rng)
    for _ in range(3):
        uniform(replay)
    children = []
    for _ in range(2):
        mu = min(max(0.3 * math.exp(normal(replay)), MU_MIN), 1.0)
        cond = list("1#0")
        for j in range(3):
            if uniform(replay) < mu:
                cond[j] = "#" if cond[j] != "#" else "110"[j]
        children.append(("".join(cond), mu))
    got = {condition_string(p.cond[i]): float(p.mu[i]) for i in range(p.n_macro)}
    for cond, mu in children:
        if cond != "1#0":  # a child identical to its parent merges into it (keeps 0.3)
            assert got[cond] == pytest.approx(mu)
    assert got["1#0"] == 0.3


def test_fixed_rate_children_mutate_at_mu_whatever_their_parents_column_says():
    p = population([cl(condition="1#0", fitness=0.5, mutation_rate=0.0)])
    g = ga_params(XCSConfig(N=100, chi=0.0, mu=1.0, mutate_action=False), 2)
    assert run_ga(p.arrays, idx(0), bits("110"), 30, g, new_state(0))
    assert condition_string(p.cond[1]) == "#1#" and p.mu[1] == 1.0  # every allele flipped


def learn_mux6(model: XCS, steps: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        x = rng.integers(0, 2, 6).astype(np.int8)
        a = model.act(x, True)
        model.learn(x, a, 1000.0 if a == x[2 + 2 * x[0] + x[1]] else 0.0, None, True)


def test_self_adaptive_rates_spread_and_round_trip_through_a_saved_model(tmp_path):
    m = XCS(6, 2, XCSConfig(N=200, self_adaptive_mutation=True), seed=4)
    learn_mux6(m, 600, 0)
    n = m.population.n_macro
    rates = m.population.mu[:n]
    assert ((rates >= MU_MIN) & (rates <= 1.0)).all() and len(np.unique(rates)) > n // 2
    m.save(tmp_path / "m.json")
    back = XCS.from_file(tmp_path / "m.json")
    assert np.array_equal(back.population.mu[:n], rates)
    learn_mux6(m, 200, 1)
    learn_mux6(back, 200, 1)
    assert m.to_dict() == back.to_dict()


def test_default_rates_are_the_configs_and_old_files_load_with_it(tmp_path):
    m = XCS(6, 2, XCSConfig(N=200, mu=0.05), seed=4)
    learn_mux6(m, 300, 0)
    data = m.to_dict()
    assert {c["mutation_rate"] for c in data["classifiers"]} == {0.05}
    for c in data["classifiers"]:
        del c["mutation_rate"]  # a file written before the field existed
    back = XCS(6, 2)
    back.load_dict(data)
    assert (back.population.mu[: back.population.n_macro] == 0.05).all()


@pytest.mark.parametrize("bad", [1.5, -0.1, float("nan"), "0.3", True])
def test_a_bad_saved_rate_is_refused_by_name(bad):
    m = XCS(6, 2, XCSConfig(N=200), seed=4)
    learn_mux6(m, 50, 0)
    data = json.loads(json.dumps(m.to_dict()))
    data["classifiers"][0]["mutation_rate"] = bad
    with pytest.raises(ValueError, match="classifier 0: mutation_rate"):
        XCS(6, 2).load_dict(data, "m.json")
