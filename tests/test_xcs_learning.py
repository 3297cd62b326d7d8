"""A short learning smoke test: XCS learns the 6-multiplexer (not a benchmark)."""

import numpy as np

from sgxcs.config import XCSConfig
from sgxcs.xcs import XCS


def mux6(bits):
    """6-multiplexer: address bits 0-1 select one of data bits 2-5."""
    return int(bits[2 + 2 * int(bits[0]) + int(bits[1])])


def test_mux6_by_hand():
    assert mux6([1, 0, 0, 0, 1, 0]) == 1  # address 2 -> bit 4
    assert mux6([0, 1, 1, 0, 1, 1]) == 0  # address 1 -> bit 3
    assert mux6([1, 1, 0, 0, 0, 1]) == 1  # address 3 -> bit 5


def test_xcs_learns_the_6_multiplexer():
    model = XCS(6, 2, XCSConfig(N=400), seed=2015)
    rng = np.random.default_rng(0)
    correct = []
    for _ in range(3000):
        x = rng.integers(0, 2, 6).astype(np.int8)  # explore problem: learn
        a = model.act(x, explore=True)
        model.learn(x, a, 1000.0 if a == mux6(x) else 0.0)
        x = rng.integers(0, 2, 6).astype(np.int8)  # exploit problem: test only
        correct.append(model.act(x, explore=False) == mux6(x))
    assert np.mean(correct[-500:]) >= 0.95
    assert model.micro_size() <= 400
    # the population has found accurate general rules: some classifier with three '#'
    # (the 6-multiplexer's optimal rules, e.g. 000###) is accurate and experienced
    rules = model.rules()
    assert any(r.condition.count("#") == 3 and r.error < 10.0 and r.experience > 20 for r in rules)
