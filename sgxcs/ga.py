"""The genetic algorithm of XCS: selection, crossover, mutation, subsumption and deletion.

Each routine follows the procedure of the same name in Butz & Wilson's algorithmic description
(2001). All randomness comes from the generator state (``sgxcs.random``) of the XCS that calls them.
Parameters travel as one named tuple, ``GAParams`` (see ``ga_params``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .config import CROSSOVERS, MUTATIONS, SELECTIONS, XCSConfig
from .population import DONT_CARE, META_MACRO, META_MICRO, insert_summing, remove
from .random import below, normal, uniform

SEL_ROULETTE, SEL_TOURNAMENT = 0, 1
X_UNIFORM, X_ONE_POINT, X_TWO_POINT = 0, 1, 2
MUT_NICHE, MUT_FREE = 0, 1
#: The smallest self-adapted mutation rate (xcsf's MU_EPSILON).
MU_MIN = 0.0005


class GAParams(NamedTuple):
    """The parameters the GA, subsumption and deletion read, by Butz & Wilson's names."""

    theta_ga: float  # θGA
    chi: float  # χ, crossover probability
    mu: float  # μ, mutation probability per allele (and of the action)
    theta_sub: float  # θsub
    epsilon0: float  # ε0
    N: float  # population size in micro-classifiers
    theta_del: float  # θdel
    delta: float  # δ
    selection: int  # SEL_ROULETTE or SEL_TOURNAMENT
    tau: float  # tournament size, fraction of [A]
    crossover: int  # X_UNIFORM, X_ONE_POINT or X_TWO_POINT
    mutate_action: bool
    do_ga_subsumption: bool
    n_actions: int
    fitness_reduction: float  # a child's fitness is its parents' times this (0.1)
    error_reduction: float  # a child's error is its parents' times this (1.0)
    mutation: int  # MUT_NICHE or MUT_FREE
    subsume_in_set: bool  # a child no parent subsumes may be subsumed by a member of [A]
    child_mean_prediction: bool  # a crossed child's p is its parents' mean
    self_adaptive: bool  # each classifier carries its own μ, adapted in every child
    specify: bool  # the Specify operator runs where the GA does (Lanzi 1999; sgxcs.specify)
    n_sp: float  # N_sp, the mean experience of [A] Specify waits for
    p_sp: float  # P_sp, the chance Specify sets each '#' to the input's bit


def ga_params(c: XCSConfig, n_actions: int) -> GAParams:
    """The GA parameters of config ``c``."""
    return GAParams(
        theta_ga=float(c.theta_ga),
        chi=float(c.chi),
        mu=float(c.mu),
        theta_sub=float(c.theta_sub),
        epsilon0=float(c.epsilon0),
        N=float(c.N),
        theta_del=float(c.theta_del),
        delta=float(c.delta),
        selection=SELECTIONS.index(c.selection),
        tau=float(c.tournament_size),
        crossover=CROSSOVERS.index(c.crossover),
        mutate_action=bool(c.mutate_action),
        do_ga_subsumption=bool(c.do_ga_subsumption),
        n_actions=int(n_actions),
        fitness_reduction=float(c.fitness_reduction),
        error_reduction=float(c.error_reduction),
        mutation=MUTATIONS.index(c.mutation),
        subsume_in_set=c.ga_subsumers == "action_set",
        child_mean_prediction=c.child_prediction == "mean",
        self_adaptive=bool(c.self_adaptive_mutation),
        specify=bool(c.specify),
        n_sp=float(c.n_sp),
        p_sp=float(c.p_sp),
    )


#: How many floats ``ga_array`` gives.
GA_FIELDS = len(GAParams._fields)


def ga_array(g: GAParams) -> np.ndarray:
    """``g`` as a float array, the cheap form to pass into compiled code (``ga_from`` names it
    again there: numba types a named tuple argument through a slow path)."""
    return np.array([float(v) for v in g])


@njit(cache=True)
def ga_from(a: np.ndarray) -> GAParams:
    """The ``GAParams`` of ``ga_array`` (inside compiled code)."""
    return GAParams(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], int(a[8]), a[9], int(a[10]),
                    a[11] > 0.0, a[12] > 0.0, int(a[13]), a[14], a[15], int(a[16]), a[17] > 0.0,
                    a[18] > 0.0, a[19] > 0.0, a[20] > 0.0, a[21], a[22])  # fmt: skip


# -- deletion ---------------------------------------------------------------------------------


@njit(inline="always")
def vote_of(a_s, num, fit, exp, mean_fitness, theta_del, delta):
    """DELETION VOTE of one classifier from its own values: as * num, raised by mean_fitness /
    micro-fitness when it is experienced and its micro-fitness is below delta times the
    population's mean. Inlined into its callers (numba IR), so the deletion loop pays no call."""
    vote = a_s * num
    micro_fitness = fit / num
    if exp > theta_del and micro_fitness < delta * mean_fitness:
        vote = vote * mean_fitness / micro_fitness
    return vote


@njit(cache=True)
def deletion_vote(P, i: int, mean_fitness: float, theta_del: float, delta: float) -> float:
    """DELETION VOTE of row ``i`` (``vote_of`` on its values)."""
    return vote_of(P.aset[i], P.num[i], P.fit[i], P.exp[i], mean_fitness, theta_del, delta)


@njit(cache=True)
def delete_from_population(P, g: GAParams, rng, rows: np.ndarray) -> int:
    """DELETE FROM POPULATION: while Σnum > N, remove one micro-classifier chosen by roulette
    on the deletion vote. Row numbers held in ``rows`` are kept valid (-1 once removed).
    Returns the number of micro-classifiers removed (``deletion`` with nothing known)."""
    if P.meta[META_MICRO] <= g.N:
        return 0
    return deletion(P, g, rng, rows, np.empty((2, P.fit.shape[0])), 0)[0]


@njit(cache=True)
def deletion(P, g: GAParams, rng, rows: np.ndarray, sums: np.ndarray, known: int):
    """``delete_from_population`` given ``sums[0][:known]``, the running sums of F in row order
    of the rows ``0 .. known-1``, which no write to F, row move or removal has changed since they
    were formed (a caller that only appended rows or changed numerosities passes the ``known``
    this returned, else 0). Returns the micro-classifiers removed and the new ``known``.

    The mean fitness sums F in row order, and the roulette's wheel is the running sum of the
    votes in row order: both are serial float sums, kept exactly as they were (a sum in another
    order is another result). What is saved: F's running sums over the rows left alone since
    the last deletion (a GA's second child's deletion after its first one's), and the wheel's
    linear scan, replaced by a binary search on the
    running sums, which never decrease while every vote is >= 0 (else the scan as it was)."""
    fit, aset, exp, num, meta = P.fit, P.aset, P.exp, P.num, P.meta
    prefix, running = sums[0], sums[1]
    theta_del, delta = g.theta_del, g.delta
    removed = 0
    while meta[META_MICRO] > g.N:
        n = meta[META_MACRO]
        mean_fitness = prefix[known - 1] if known > 0 else 0.0
        for i in range(known, n):
            mean_fitness += fit[i]
            prefix[i] = mean_fitness
        known = n
        mean_fitness /= meta[META_MICRO]
        total = 0.0
        ordered = True  # the running sums never decrease (every vote >= 0, none NaN)
        for i in range(n):
            vote = vote_of(aset[i], num[i], fit[i], exp[i], mean_fitness, theta_del, delta)
            ordered &= vote >= 0.0
            total += vote
            running[i] = total
        choice = uniform(rng) * total
        victim = n - 1
        if ordered:  # the first row whose running sum exceeds choice, by bisection
            lo, hi = 0, n
            while lo < hi:
                mid = (lo + hi) >> 1
                if running[mid] > choice:
                    hi = mid
                else:
                    lo = mid + 1
            if lo < n:
                victim = lo
        else:
            for i in range(n):
                if running[i] > choice:
                    victim = i
                    break
        if num[victim] > 1:
            num[victim] -= 1  # F unchanged: its running sums stay known
            meta[META_MICRO] -= 1
        else:
            moved = remove(P, victim)
            for r in range(rows.shape[0]):
                if rows[r] == victim:
                    rows[r] = -1
                elif moved >= 0 and rows[r] == moved:
                    rows[r] = victim
            known = victim  # the rows from the victim's on changed
        removed += 1
    return removed, known


# -- subsumption -----------------------------------------------------------------------------


@njit(cache=True)
def could_subsume(P, i: int, theta_sub: float, eps0: float) -> bool:
    """COULD SUBSUME: experienced (exp > θsub) and accurate (ε < ε0)."""
    exp, err = P.exp, P.err
    return exp[i] > theta_sub and err[i] < eps0


@njit(cache=True)
def generality(cond: np.ndarray, i: int) -> int:
    """Number of '#' in the condition of row i."""
    k = 0
    for j in range(cond.shape[1]):
        if cond[i, j] == DONT_CARE:
            k += 1
    return k


@njit(cache=True)
def is_more_general_row(cond: np.ndarray, gen: int, spec_row: np.ndarray) -> bool:
    """IS MORE GENERAL: row ``gen`` has more '#' than ``spec_row`` and agrees with it wherever
    it is specific (so it matches every input ``spec_row`` matches, and more)."""
    n_gen = 0
    n_spec = 0
    for j in range(spec_row.shape[0]):
        c = cond[gen, j]
        if c == DONT_CARE:
            n_gen += 1
        elif c != spec_row[j]:
            return False
        if spec_row[j] == DONT_CARE:
            n_spec += 1
    return n_gen > n_spec


@njit(cache=True)
def does_subsume(P, gen: int, spec_row, spec_action, theta_sub, eps0) -> bool:
    """DOES SUBSUME: same action, ``gen`` could subsume and is more general."""
    act, exp, err, cond = P.act, P.exp, P.err, P.cond
    return (
        act[gen] == spec_action
        and exp[gen] > theta_sub  # COULD SUBSUME inline: a call given P costs (see Columns)
        and err[gen] < eps0
        and is_more_general_row(cond, gen, spec_row)
    )


@njit(cache=True)
def do_action_set_subsumption(P, aset_idx: np.ndarray, theta_sub, eps0, rng) -> int:
    """DO ACTION SET SUBSUMPTION: the most general classifier of [A] that could subsume absorbs
    every classifier of [A] it is more general than. Returns the number of rows removed."""
    cond, num = P.cond, P.num
    best = -1
    best_gen = -1
    for i in aset_idx:
        if could_subsume(P, i, theta_sub, eps0):
            gi = generality(cond, i)
            if best < 0 or gi > best_gen or (gi == best_gen and uniform(rng) < 0.5):
                best = i
                best_gen = gi
    if best < 0:
        return 0
    victims = np.empty(aset_idx.shape[0], dtype=np.int64)
    k = 0
    for i in aset_idx:
        if i != best and is_more_general_row(cond, best, cond[i]):
            victims[k] = i
            k += 1
    victims = np.sort(victims[:k])[::-1]  # descending, so moved rows are never victims
    for i in victims:
        num[best] += num[i]
        P.meta[META_MICRO] += num[i]
        moved = remove(P, i)
        if moved == best:
            best = i
    return k


# -- selection, crossover, mutation ---------------------------------------------------------


@njit(cache=True)
def select_roulette(P, aset_idx: np.ndarray, rng) -> int:
    """SELECT OFFSPRING: roulette wheel on fitness over [A]."""
    fit = P.fit
    total = 0.0
    for i in aset_idx:
        total += fit[i]
    choice = uniform(rng) * total
    acc = 0.0
    for i in aset_idx:
        acc += fit[i]
        if acc > choice:
            return i
    return aset_idx[aset_idx.shape[0] - 1]


@njit(cache=True)
def select_tournament(P, aset_idx: np.ndarray, tau: float, rng) -> int:
    """Tournament selection (Butz, Sastry & Goldberg 2003): each micro-classifier of [A] enters
    with probability τ; the entrant of highest micro-fitness F / num wins (the first on ties)."""
    fit, num = P.fit, P.num
    while True:
        best = -1
        best_f = -1.0
        for i in aset_idx:
            entered = False
            for _ in range(num[i]):
                if uniform(rng) < tau:
                    entered = True
            if entered and fit[i] / num[i] > best_f:
                best = i
                best_f = fit[i] / num[i]
        if best >= 0:
            return best


@njit(cache=True)
def crossover(a: np.ndarray, b: np.ndarray, kind: int, rng) -> None:
    """APPLY CROSSOVER to two condition rows in place: uniform, one-point or two-point."""
    L = a.shape[0]
    if kind == X_UNIFORM:
        for j in range(L):
            if uniform(rng) < 0.5:
                t = a[j]
                a[j] = b[j]
                b[j] = t
        return
    if kind == X_ONE_POINT:
        x = 1 + below(rng, L - 1) if L > 1 else 0
        y = L
    else:
        x = below(rng, L + 1)
        y = below(rng, L + 1)
        if x > y:
            x, y = y, x
    for j in range(x, y):
        t = a[j]
        a[j] = b[j]
        b[j] = t


@njit(cache=True)
def initial_rate(g: GAParams, rng) -> float:
    """μ of a covering classifier: the config's, or with self-adaptive mutation uniform in
    [MU_MIN, 1) (xcsf's ``sam_init``)."""
    return MU_MIN + (1.0 - MU_MIN) * uniform(rng) if g.self_adaptive else g.mu


@njit(cache=True)
def adapt_rate(mu: float, rng) -> float:
    """Log-normal self-adaptation of a child's inherited μ: μ·exp(N(0, 1)), clamped to
    [MU_MIN, 1] (xcsf's ``sam_adapt``, SAM_LOG_NORMAL)."""
    return min(max(mu * np.exp(normal(rng)), MU_MIN), 1.0)


@njit(cache=True)
def mutate(cond_row: np.ndarray, action: int, x: np.ndarray, mu: float, g: GAParams, rng) -> int:
    """APPLY MUTATION at rate ``mu`` per allele and for the action. Niche mutation: a mutated
    allele flips between '#' and the input's bit, so the child still matches x; free mutation: a
    specific allele becomes '#', a '#' a random bit. Action mutation (if on) picks another action
    uniformly. Returns the (possibly new) action."""
    free = g.mutation == MUT_FREE
    for j in range(cond_row.shape[0]):
        if uniform(rng) < mu:
            if cond_row[j] != DONT_CARE:
                cond_row[j] = DONT_CARE
            elif free:
                cond_row[j] = below(rng, 2)
            else:
                cond_row[j] = x[j]
    n_actions = g.n_actions
    if g.mutate_action and n_actions > 1 and uniform(rng) < mu:
        other = below(rng, n_actions - 1)
        if other >= action:
            other += 1
        action = other
    return action


# -- the GA -----------------------------------------------------------------------------------


@njit(cache=True)
def ga_due(P, aset_idx: np.ndarray, t: int, theta_ga: float) -> bool:
    """The GA trigger: t minus the numerosity-weighted mean time stamp of [A] exceeds θGA."""
    ts, num = P.ts, P.num
    s = 0.0
    n = 0
    for i in aset_idx:
        s += ts[i] * num[i]
        n += num[i]
    return n > 0 and t - s / n > theta_ga


@njit(cache=True)
def run_ga(P, aset_idx: np.ndarray, x: np.ndarray, t: int, g: GAParams, rng) -> bool:
    """RUN GA in [A] (situation x, time t) when due; returns True when it ran.

    Two parents by selection, two children (copies with numerosity 1 and the parents' micro
    fitness F / num); with probability χ crossover, the children then taking the parents' mean
    p (or keeping their own, ``child_prediction``), ε and F; the children's F scaled by
    ``fitness_reduction`` and ε by ``error_reduction``; mutation (at the parent's μ, first
    adapted when ``self_adaptive``); GA subsumption by a parent (or
    else by a random more general member of [A] that could subsume, ``ga_subsumers``), else
    INSERT IN POPULATION; DELETE FROM POPULATION."""
    if aset_idx.shape[0] == 0 or not ga_due(P, aset_idx, t, g.theta_ga):
        return False
    cond, act, pred, err, fit, aset, num = P.cond, P.act, P.pred, P.err, P.fit, P.aset, P.num
    for i in aset_idx:
        P.ts[i] = t
    if g.selection == SEL_TOURNAMENT:
        p1 = select_tournament(P, aset_idx, g.tau, rng)
        p2 = select_tournament(P, aset_idx, g.tau, rng)
    else:
        p1 = select_roulette(P, aset_idx, rng)
        p2 = select_roulette(P, aset_idx, rng)
    L = cond.shape[1]
    children = np.empty((2, L), dtype=np.int8)
    children[0, :] = cond[p1, :]
    children[1, :] = cond[p2, :]
    c_act = np.empty(2, dtype=np.int64)
    c_act[0], c_act[1] = act[p1], act[p2]
    # the children's p, ε, F (their parents' micro fitness), as and μ (their own parent's,
    # self-adapted below, crossover swapping alleles only; else the config's), a row each
    traits = np.empty((5, 2))
    c_pred, c_err, c_fit, c_as, c_mu = traits[0], traits[1], traits[2], traits[3], traits[4]
    c_pred[0], c_pred[1] = pred[p1], pred[p2]
    c_err[0], c_err[1] = err[p1], err[p2]
    c_fit[0], c_fit[1] = fit[p1] / num[p1], fit[p2] / num[p2]
    c_as[0], c_as[1] = aset[p1], aset[p2]
    if g.self_adaptive:
        c_mu[0], c_mu[1] = P.mu[p1], P.mu[p2]
    else:
        c_mu[0], c_mu[1] = g.mu, g.mu
    if uniform(rng) < g.chi:
        crossover(children[0], children[1], g.crossover, rng)
        if g.child_mean_prediction:
            c_pred[:] = (pred[p1] + pred[p2]) / 2.0
        c_err[:] = (err[p1] + err[p2]) / 2.0
        c_fit[:] = (c_fit[0] + c_fit[1]) / 2.0
    c_fit *= g.fitness_reduction
    c_err *= g.error_reduction
    # rows followed through deletions: the parents, then [A]
    tracked = np.empty(2 + aset_idx.shape[0], dtype=np.int64)
    tracked[0], tracked[1] = p1, p2
    tracked[2:] = aset_idx
    for k in range(2):
        if g.self_adaptive:
            c_mu[k] = adapt_rate(c_mu[k], rng)
        c_act[k] = mutate(children[k], c_act[k], x, c_mu[k], g, rng)
    # F's running sums, and the votes', for the two deletions: a child's INSERT runs F's in its
    # search (``insert_summing``), the second one only from the first deletion's victim on
    sums = np.empty((2, cond.shape[0]))
    known = 0
    for k in range(2):
        subsumer = -1
        if g.do_ga_subsumption:
            for q in range(2):
                pq = tracked[q]
                if pq >= 0 and does_subsume(P, pq, children[k], c_act[k], g.theta_sub, g.epsilon0):
                    subsumer = pq
                    break
            if subsumer < 0 and g.subsume_in_set:
                subsumer = random_subsumer(P, tracked[2:], children[k], c_act[k], g, rng)
        if subsumer >= 0:
            num[subsumer] += 1
            P.meta[META_MICRO] += 1
        else:
            known = insert_summing(P, children[k], c_act[k], c_pred[k], c_err[k], c_fit[k],
                                   c_as[k], t, c_mu[k], sums[0], known)[1]  # fmt: skip
        known = deletion(P, g, rng, tracked, sums, known)[1]
    return True


@njit(cache=True)
def random_subsumer(P, rows: np.ndarray, child, action: int, g: GAParams, rng) -> int:
    """A uniformly chosen live row of ``rows`` that DOES SUBSUME the child, or -1 (xcsf)."""
    found = np.empty(rows.shape[0], dtype=np.int64)
    k = 0
    for i in rows:
        if i >= 0 and does_subsume(P, i, child, action, g.theta_sub, g.epsilon0):
            found[k] = i
            k += 1
    return found[below(rng, k)] if k > 0 else -1
