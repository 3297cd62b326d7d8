"""Metrics of teaching, for the ``teaching`` entry of a guided run's ``summary.json``.

Every ``[run] teaching_every`` problems (``EVERY`` = 100 by default: after the problems
numbered ``EVERY - 1``, ``2 EVERY - 1``, ..., and after the last one; the probe only queries the
models, ``predict`` changes nothing, so the run is the one without it) the probe reads:

- **the greedy policy over all reachable states**: the share of the task's reachable states
  (``envs.values``: the env's own transitions) in which every greedy action of the Task Model
  is optimal under Q*; the signals the teacher had given when it first reached 50%, 75% and
  100% (the thresholds of Loftin et al.'s SABL, AAMAS 2014 / JAAMAS 2016), and the problem;
- **the meaning recovered**: whether the Social Model ranks the evaluative signals right, i.e.
  for each pointing, the signal of one head movement above the other's for every action whose
  true values differ (nod above shake for a press on the button task), with the signals'
  meaning of that problem (a teacher's ``inverted`` and a meaning switch counted); in
  ``qvalue`` mode also each signal's best action (pointing at ``i``: gaze at ``i``, its action)
  above the others. A signal's true value is the mean over its task states of the immediate
  reward (``reward`` mode) or of Q* (``qvalue``), as ``sgxcs diagnose`` has it. It gives the
  first probe where the ranking was right, the first from which it stayed right to the end
  (None: wrong at the end), and whether it stayed so from its first time.

With a meaning switch (``teacher.switch_at``) it also gives the probes from the switch until
the ranking and the greedy policy are right again. The cost: one ``predict`` per reachable
state and one per signal each probe (25 + 10 on 5 buttons: about 1 ms, more than a problem
of the button task), so every 100 problems it is about 1.5% of a run (docs/teachers.md). A
run without a teacher, or whose task's transitions cannot be enumerated, gets no probe (no
cost); a teacher without ``correct_signal`` gets no meaning.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from experiments.run.build import Run
from experiments.run.trials import Trial

#: Problems between two probes by default (``[run] teaching_every``; the resolution of every
#: figure below, in problems).
EVERY = 100
#: The SABL thresholds: shares of the reachable states with an optimal greedy action.
THRESHOLDS = (0.5, 0.75, 1.0)


def _gamma(model: Any) -> float:
    for holder in ("config", "params"):
        g = getattr(getattr(model, holder, None), "gamma", None)
        if isinstance(g, float | int):
            return float(g)
    return 0.7  # Table 1's


class TeachingMetrics:
    """The probes of one guided run (``after`` each trial) and their figures (``summary``)."""

    def __init__(self, run: Run, every: int = EVERY) -> None:
        self.run = run
        self.every = int(every)
        self.last = run.settings.problems
        self._values: Any = None
        self._layout: Any = object()
        #: (problem, signals, share of optimal states, meaning ranked right) of each probe
        self.probes: list[tuple[int, int, float, bool | None]] = []

    @classmethod
    def for_run(cls, run: Run) -> TeachingMetrics | None:
        """The metrics of ``run`` every ``run.teaching_every`` problems, or None where there is
        nothing to measure (no teacher, ``teaching_every = 0``, or a task whose transitions
        cannot be enumerated)."""
        every = run.settings.teaching_every
        if run.teacher is None or every == 0 \
                or not callable(getattr(run.env.unwrapped, "transitions", None)):  # fmt: skip
            return None
        return cls(run, every)

    def after(self, trial: Trial) -> None:
        """Probe after every ``every``-th trial and after the last one."""
        p = trial.problem
        if (p + 1) % self.every == 0 or p + 1 == self.last:
            self.probe(p, trial.signals)

    # -- the probe ---------------------------------------------------------------------------

    def _model(self) -> None:
        """Reachable states, Q* and the signals' true rankings, once per layout of the task."""
        from envs.values import solve

        run = self.run
        env = run.env.unwrapped
        values = solve(run.env, _gamma(run.agent.task_model))
        t = values.transitions
        self._values = values
        self._x = [run.encode_state(o) for o in t.observations]
        self._optimal = values.optimal
        #: per meaning (False: the correct signals', True: nod and shake swapped), the checks:
        #: (signal, its encoding, its best actions or None, [(other, encoding, actions whose
        #: true values differ, the sign of signal - other there)])
        self._checks: dict[bool, list[tuple[Any, Any, Any, Any]]] = {}
        correct = getattr(run.teacher, "correct_signal", None)
        if run.agent.social_model is not None and correct is not None:
            qvalue = run.agent.config.social_mode == "qvalue"
            truth_of = values.q if qvalue else values.reward
            by_signal: dict[Any, list[int]] = {}
            for k, o in enumerate(t.observations):
                by_signal.setdefault(correct(o), []).append(k)
            for flip in (False, True):
                truth = {(s.flipped() if flip else s): truth_of[ks].mean(axis=0)
                         for s, ks in by_signal.items()}  # fmt: skip
                checks = []
                for sig, v in truth.items():
                    best = np.isclose(v, v.max()) if qvalue else None
                    other = sig.flipped()
                    pairs = []
                    if other in truth:
                        differ = ~np.isclose(v, truth[other])
                        if differ.any():
                            pairs.append((other, differ, np.sign(v - truth[other])[differ]))
                    checks.append((sig, best, pairs))
                self._checks[flip] = checks
        self._layout = getattr(env, "layout_id", None)

    def share_optimal(self) -> float:
        """The share of reachable states whose greedy actions are all optimal."""
        predict = self.run.agent.task_model.predict
        preds = [predict(x) for x in self._x]
        support = np.array([p.support for p in preds])
        values = np.where(support, np.array([p.system for p in preds]), -np.inf)
        greedy = values == values.max(axis=1, keepdims=True)
        ok = support.any(axis=1) & (self._optimal | ~greedy).all(axis=1)
        return float(ok.mean())

    def _inverted(self, problem: int) -> bool:
        """Whether nod and shake mean the opposite of the correct signal's in ``problem``."""
        teacher = self.run.teacher
        switched = getattr(teacher, "switched", None)
        flip = bool(getattr(teacher, "inverted", False))
        return flip != bool(switched(problem)) if switched is not None else flip

    def ranks_right(self, problem: int) -> bool | None:
        """Whether the Social Model ranks the evaluative signals right (module doc); None
        without a meaning to check."""
        if not self._checks:
            return None
        run = self.run
        predict, encode = run.agent.social_model.predict, run.encode_signal
        checks = self._checks[self._inverted(problem)]
        pred = {sig: predict(encode(sig)) for sig, _, _ in checks}
        for sig, best, pairs in checks:
            p = pred[sig]
            if best is not None:  # qvalue: the signal's best action above the others
                if not p.support.all():
                    return False
                if not p.confident[best].min() > p.confident[~best].max(initial=-np.inf):
                    return False
            for other, differ, sign in pairs:
                q = pred[other]
                if not (p.support & q.support)[differ].all():
                    return False
                if (np.sign(p.confident - q.confident)[differ] != sign).any():
                    return False
        return True

    def probe(self, problem: int, signals: int) -> None:
        """Read the models after ``problem``, the teacher having given ``signals``."""
        layout = getattr(self.run.env.unwrapped, "layout_id", None)
        if self._values is None or layout != self._layout:
            self._model()
        self.probes.append((problem, signals, self.share_optimal(), self.ranks_right(problem)))

    # -- the figures -------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """The ``teaching`` entry of ``summary.json`` (problems 0-based, as in trials.csv)."""
        probes = self.probes
        out: dict[str, Any] = {"every": self.every, "probes": len(probes)}
        if self._values is not None:
            out["states"] = len(self._x)
        out["optimal_share_final"] = round(probes[-1][2], 4) if probes else None
        to: dict[str, Any] = {}
        for th in THRESHOLDS:
            hit = next(((p, s) for p, s, share, _ in probes if share >= th - 1e-12), None)
            to[str(th)] = None if hit is None else {"problem": hit[0], "signals": hit[1]}
        out["to_optimal"] = to
        right = [(p, r) for p, _, _, r in probes if r is not None]
        if right:
            out["meaning"] = _recovery(right)
        k = getattr(self.run.teacher, "options", None)
        k = getattr(k, "switch_at", None)
        if k is not None:
            after = [(p, r) for p, r in right if p >= k]
            policy = next((p for p, _, share, _ in probes if p >= k and share >= 1.0), None)
            out["switch"] = {
                "at": k,
                "meaning": _recovery(after) if after else None,
                "policy_optimal_from": policy,
            }
        return out


def _recovery(right: list[tuple[int, bool]]) -> dict[str, Any]:
    """First probe right, first from which it stays right to the end, and whether it stayed."""
    first = next((p for p, r in right if r), None)
    stays_from = None
    for p, r in reversed(right):
        if not r:
            break
        stays_from = p
    return {"first_right": first, "right_from": stays_from,
            "stays": first is not None and first == stays_from}  # fmt: skip
