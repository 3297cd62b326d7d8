"""The compiled entry points called past numba's dispatcher (``sgxcs.cycle._Compiled``) give the
same models as the dispatcher, whatever the layout of the states passed in."""

import numpy as np
import pytest

from sgxcs import cycle
from sgxcs.config import XCSConfig
from sgxcs.xcs import XCS

ENTRY_POINTS = [v for v in vars(cycle).values() if isinstance(v, cycle._Compiled)]


def multistep_run(states: list[np.ndarray], seed: int) -> dict:
    """Act, learn (multi-step and final), bootstrap, predict: every entry point is used."""
    m = XCS(8, 3, XCSConfig(N=120, theta_ga=5.0), seed=seed)
    for k in range(len(states) - 1):
        x, nx = states[k], states[k + 1]
        a = m.act(x, k % 3 != 0)
        m.predict(nx)
        if k % 5 == 4:
            m.learn(x, a, 1000.0 if a == 1 else 0.0, None, True)
        else:
            m.learn(x, a, 10.0 * a, nx, False)
        if k % 7 == 0:
            m.learn(nx, 2, 3.0, x, False)  # a learn without act: covered [A], flushed later
        if k % 11 == 0:
            m.learn(nx, 1, 50.0, None, True)  # a learn without act that ends: learn_now
        if k % 4 == 0:
            m.learn_targets(x, np.array([5.0, 0.0, 700.0]), np.array([True, False, True]),
                            ga=True)  # fmt: skip
    return m.to_dict()


def test_entry_points_give_the_dispatchers_results(monkeypatch):
    rng = np.random.default_rng(0)
    states = [rng.integers(0, 2, 8).astype(np.int8) for _ in range(400)]
    fast = multistep_run(states, 3)
    for e in ENTRY_POINTS:
        monkeypatch.setattr(e, "call", e.dispatcher)  # the dispatcher, typing every call
    assert multistep_run(states, 3) == fast
    assert len(ENTRY_POINTS) == 8


@pytest.mark.parametrize("layout", ["strided", "readonly", "int64", "list"])
def test_states_of_any_layout_are_made_contiguous_first(layout):
    rng = np.random.default_rng(1)
    plain = [rng.integers(0, 2, 8).astype(np.int8) for _ in range(200)]
    if layout == "strided":
        block = np.zeros((200, 16), dtype=np.int8)
        block[:, ::2] = plain
        states = [row[::2] for row in block]  # views with stride 2
        assert not states[0].flags.c_contiguous
    elif layout == "readonly":
        states = [s.copy() for s in plain]
        for s in states:
            s.flags.writeable = False
    elif layout == "int64":
        states = [s.astype(np.int64) for s in plain]
    else:
        states = [s.tolist() for s in plain]
    assert multistep_run(states, 5) == multistep_run(plain, 5)


def test_the_remembered_action_set_is_used_only_while_it_is_valid():
    from sgxcs.population import META_SET_VERSION, META_VERSION, member_rows, remove, rows_of

    m = XCS(6, 2, XCSConfig(N=60), seed=2)
    rng = np.random.default_rng(2)
    hits = misses = 0
    for _ in range(300):
        x = rng.integers(0, 2, 6).astype(np.int8)
        a = m.act(x, True)
        P = m.population.arrays
        uids = m._chosen[2]
        rows = member_rows(P, uids)
        assert np.array_equal(rows, rows_of(P, uids))  # the same rows, whichever way
        if P.meta[META_SET_VERSION] == P.meta[META_VERSION]:
            hits += 1
        else:
            misses += 1
        assert len(member_rows(P, uids[:-1])) == len(uids) - 1  # another set: looked up
        m.learn(x, a, 1000.0 * (a == x[0]), None, True)
    assert hits > 100 and misses == 0  # single-step: nothing moves between act and learn
    m.act(np.zeros(6, dtype=np.int8), True)
    P, uids = m.population.arrays, m._chosen[2]
    assert P.meta[META_SET_VERSION] == P.meta[META_VERSION]
    remove(P, int(rows_of(P, uids)[0]))  # a member goes, the last row moves into its place
    assert P.meta[META_SET_VERSION] != P.meta[META_VERSION]  # the remembered set is stale
    assert np.array_equal(member_rows(P, uids), rows_of(P, uids))
    assert len(member_rows(P, uids)) == len(uids) - 1


def test_a_ctrl_c_inside_a_compiled_call_surfaces_as_itself():
    # Python reports a KeyboardInterrupt left set by a directly called entry point as a
    # SystemError caused by it (tests/test_cli_interrupt.py sends real SIGINTs)
    stop = KeyboardInterrupt()
    wrapped = SystemError("returned a result with an exception set")
    wrapped.__cause__ = stop
    assert cycle._interrupted(wrapped) is stop
    other = SystemError("something else")
    assert cycle._interrupted(other) is other
