"""Reinforcement component of XCS: UPDATE SET and UPDATE FITNESS (Butz & Wilson 2001).

Parameters travel as one float array indexed by the ``U_*`` constants (see ``update_params``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .config import XCSConfig

U_BETA, U_ALPHA, U_EPS0, U_NU, U_MAM, U_OLD_ERROR = 0, 1, 2, 3, 4, 5
N_UPDATE_PARAMS = 6


def update_params(c: XCSConfig) -> np.ndarray:
    u = np.zeros(N_UPDATE_PARAMS, dtype=np.float64)
    u[U_BETA] = c.beta
    u[U_ALPHA] = c.alpha
    u[U_EPS0] = c.epsilon0
    u[U_NU] = c.nu
    u[U_MAM] = float(c.mam)
    u[U_OLD_ERROR] = float(c.error_update == "old_prediction")
    return u


@njit(cache=True)
def update_set(P, aset_idx: np.ndarray, target: float, u: np.ndarray, experience: bool) -> None:
    """UPDATE SET: move prediction p, error ε and action-set size as of every classifier of [A]
    toward the target P, then update fitness.

    With ``experience`` the classifier's experience grows by one and the moyenne adaptative
    modifiée applies (rate 1/exp while exp < 1/β); without it, the plain rate β is used and exp
    is left alone (for updates that are not environment experience, e.g. a social bootstrap).
    ε uses the updated p (Butz & Wilson) or, with ``U_OLD_ERROR``, the p before this update.
    """
    pred, err, aset, exp, num = P[2], P[3], P[5], P[6], P[8]
    beta = u[U_BETA]
    mam = u[U_MAM] > 0.0
    old_error = u[U_OLD_ERROR] > 0.0
    set_size = 0.0
    for i in aset_idx:
        set_size += num[i]
    for i in aset_idx:
        rate = beta
        if experience:
            exp[i] += 1
            if mam and exp[i] < 1.0 / beta:
                rate = 1.0 / exp[i]
        if old_error:
            err[i] += rate * (abs(target - pred[i]) - err[i])
            pred[i] += rate * (target - pred[i])
        else:
            pred[i] += rate * (target - pred[i])
            err[i] += rate * (abs(target - pred[i]) - err[i])
        aset[i] += rate * (set_size - aset[i])
    update_fitness(P, aset_idx, u)


@njit(cache=True)
def accuracy(error: float, eps0: float, alpha: float, nu: float) -> float:
    """κ: 1 below the accuracy criterion ε0, α (ε/ε0)^-ν above it."""
    if error < eps0:
        return 1.0
    return alpha * (error / eps0) ** (-nu)


@njit(cache=True)
def update_fitness(P, aset_idx: np.ndarray, u: np.ndarray) -> None:
    """UPDATE FITNESS: F moves with rate β toward the relative accuracy κ·num / Σ κ·num in [A]."""
    err, fit, num = P[3], P[4], P[8]
    kappa = np.empty(aset_idx.shape[0])
    total = 0.0
    for k in range(aset_idx.shape[0]):
        i = aset_idx[k]
        kappa[k] = accuracy(err[i], u[U_EPS0], u[U_ALPHA], u[U_NU])
        total += kappa[k] * num[i]
    if total <= 0.0:
        return
    for k in range(aset_idx.shape[0]):
        i = aset_idx[k]
        fit[i] += u[U_BETA] * (kappa[k] * num[i] / total - fit[i])
