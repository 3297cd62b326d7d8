"""Load every compiled XCS routine before a timed run (``warm_up``): its own module so that the
XCS and the routines that drive two of them (``sgxcs.guided_learn``) need not import each other."""

from __future__ import annotations

import numpy as np

from .config import XCSConfig
from .guided_learn import learn_pair
from .xcs import XCS


def warm_up() -> None:
    """Load every compiled routine (from numba's cache, or compile it) with a throwaway XCS, so
    that a timed run does not pay for it. Touches no other model's state or random numbers."""
    x = XCS(4, 2, XCSConfig(N=8, theta_ga=0.0), seed=0)
    s = np.array([0, 1, 1, 0], dtype=np.int8)
    for _ in range(12):
        a = x.act(s, True)
        x.learn(s, a, 1.0, s, False)
        x.learn(s, x.act(s, False), 0.0, None, True)
    x.learn(s, 1, 1.0, None, True)  # a fresh [A], updated at once (``learn_now``)
    x.learn_targets(s, np.zeros(2), np.ones(2, dtype=np.bool_), ga=True)
    x.predict(s)
    social = XCS(3, 2, XCSConfig(N=8), seed=1)
    signal = np.array([1, 0, 1], dtype=np.int8)
    social.learn(signal, 0, 1.0, None, True)
    boot = (True, 0, 1.0, False, 20.0, 10.0, True, False, 1.0)
    a, _ = x.act_guided(s, True, social, signal, np.zeros(2, dtype=np.bool_), boot)
    learn_pair(x, social, s, a, 1.0, None, True, signal)  # both models' last step: one call


__all__ = ["warm_up"]
