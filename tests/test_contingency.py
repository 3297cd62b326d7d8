"""The count-based Contingency Model: joint counts and argmax P(signal | task state)."""

from __future__ import annotations

import numpy as np
import pytest

from sgxcs.contingency import CountContingency

A = np.array([1, 0, 1], dtype=np.int8)
B = np.array([0, 1, 1], dtype=np.int8)
NOD = np.array([1, 0, 0, 1], dtype=np.int8)
SHAKE = np.array([0, 1, 0, 1], dtype=np.int8)


def test_unknown_state_has_no_social_state():
    c = CountContingency()
    assert c.social_state(A) is None
    assert not c.knows(A)
    assert c.probabilities(A) == []


def test_argmax_of_the_conditional_counts():
    c = CountContingency()
    for sig in (NOD, SHAKE, SHAKE):
        c.observe(A, sig)
    c.observe(B, NOD)
    assert np.array_equal(c.social_state(A), SHAKE)
    assert np.array_equal(c.social_state(B), NOD)
    probs = sorted(p for _, p in c.probabilities(A))
    assert probs == pytest.approx([1 / 3, 2 / 3])
    assert len(c) == 2 and c.observations == 4


def test_ties_go_to_the_signal_seen_first():
    c = CountContingency()
    c.observe(A, SHAKE)
    c.observe(A, NOD)
    assert np.array_equal(c.social_state(A), SHAKE)


def test_states_given_as_lists_or_tuples_share_keys_with_arrays():
    c = CountContingency()
    c.observe([1, 0, 1], (2, 3, 1))
    assert c.social_state(A) == (2, 3, 1)  # a list is keyed like the array; signals kept as given
    c.observe(A, NOD)
    c.observe(A, NOD)
    assert np.array_equal(c.social_state((1, 0, 1)), NOD)


def test_none_signal_refused():
    with pytest.raises(ValueError, match="signal is None"):
        CountContingency().observe(A, None)


def test_hashable_signals_of_other_kinds_are_kept_as_they_are():
    c = CountContingency()
    c.observe(A, ("nod", "button 3"))
    assert c.social_state(A) == ("nod", "button 3")
