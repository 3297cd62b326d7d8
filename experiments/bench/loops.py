"""The raw loops: each system alone on a pre-generated problem sequence, explore and exploit
problems alternating, the time of each problem accumulated by mode."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from experiments.bench.problems import MazeTask, MuxTask, Problem
from experiments.bench.systems import MAZE_STEPS, REWARD


@dataclass
class Loop:
    """What one raw loop measured."""

    explore_s: float = 0.0
    exploit_s: float = 0.0
    n_explore: int = 0
    n_exploit: int = 0
    explore_steps: int = 0
    exploit_steps: int = 0
    exploit_outcome: list[float] = field(default_factory=list)  # correct (mux) / steps (maze)
    exploit_optimal: list[int] = field(default_factory=list)
    macro: int = 0
    micro: int = 0

    def record_maze(self, explore: bool, dt: float, steps: int, optimal: int) -> None:
        """Add one maze problem's time and steps to its mode's totals."""
        if explore:
            self.explore_s += dt
            self.n_explore += 1
            self.explore_steps += steps
        else:
            self.exploit_s += dt
            self.n_exploit += 1
            self.exploit_steps += steps
            self.exploit_outcome.append(float(steps))
            self.exploit_optimal.append(optimal)

    def rates(self) -> dict[str, float]:
        total = self.explore_s + self.exploit_s
        return {
            "explore_per_s": self.n_explore / self.explore_s if self.explore_s else float("nan"),
            "exploit_per_s": self.n_exploit / self.exploit_s if self.exploit_s else float("nan"),
            "alternating_per_s": (self.n_explore + self.n_exploit) / total
            if total
            else float("nan"),
        }


def exploit_mode(exploit_learning: str) -> tuple[bool, bool]:
    """(learn, ga) of exploit problems under ``run.exploit_learning``: "none" (learn nothing),
    "update" ([A] updated, no GA / EA) or "full" (GA / EA too)."""
    from experiments.run.config import EXPLOIT_LEARNING

    if not isinstance(exploit_learning, str) or exploit_learning not in EXPLOIT_LEARNING:
        raise ValueError(
            f"exploit_learning={exploit_learning!r}: expected one of {list(EXPLOIT_LEARNING)}"
        )
    return exploit_learning != "none", exploit_learning == "full"


def sgxcs_mux(model, task: MuxTask, n: int, exploit_learning: str = "none") -> Loop:
    act, learn, pc = model.act, model.learn, time.perf_counter
    learn_exploit, ga = exploit_mode(exploit_learning)
    X, Y = task.X, task.Y.tolist()
    out = Loop()
    for i in range(n):
        x, y = X[i], Y[i]
        if i % 2 == 0:
            t0 = pc()
            a = act(x, True)
            learn(x, a, REWARD if a == y else 0.0, None, True)
            out.explore_s += pc() - t0
        else:
            t0 = pc()
            a = act(x, False)
            if learn_exploit:
                learn(x, a, REWARD if a == y else 0.0, None, True, ga=ga)
            out.exploit_s += pc() - t0
            out.exploit_outcome.append(float(a == y))
    out.n_explore, out.n_exploit = (n + 1) // 2, n // 2
    out.explore_steps, out.exploit_steps = out.n_explore, out.n_exploit
    out.exploit_optimal = [int(v) for v in out.exploit_outcome]
    out.macro, out.micro = model.size(), model.micro_size()
    return out


def xcsf_greedy_ea(x) -> tuple[Callable[[], Any], Callable[[], Any]]:
    """Two calls that make xcsf's explore steps greedy and back: xcsf runs its EA on explore
    steps only (``xcs_rl_update``), so a greedy step that runs the EA ("full" exploit
    learning) is an explore step with P_explore 0."""
    p_explore = x.get_params()["p_explore"]
    return (lambda: x.set_params(p_explore=0.0)), (lambda: x.set_params(p_explore=p_explore))


def xcsf_mux(x, task: MuxTask, n: int, exploit_learning: str = "none") -> Loop:
    pc = time.perf_counter
    learn_exploit, ea = exploit_mode(exploit_learning)
    greedy, restore = xcsf_greedy_ea(x)
    Xf, Y = task.Xf, task.Y.tolist()
    init_trial, init_step, decision = x.init_trial, x.init_step, x.decision
    update, end_step, end_trial = x.update, x.end_step, x.end_trial
    out = Loop()
    for i in range(n):
        s, y = Xf[i], Y[i]  # a view into Xf: xcsf keeps the pointer until end_step
        if i % 2 == 0:
            t0 = pc()
            init_trial()
            init_step()
            a = decision(s, True)
            update(1.0 if a == y else 0.0, True)
            end_step()
            end_trial()
            out.explore_s += pc() - t0
        else:
            t0 = pc()
            init_trial()
            init_step()
            if ea:
                greedy()
            a = decision(s, ea)  # xcsf's exploit update runs no EA; "full" explores greedily
            if learn_exploit:
                update(1.0 if a == y else 0.0, True)
            if ea:
                restore()
            end_step()
            end_trial()
            out.exploit_s += pc() - t0
            out.exploit_outcome.append(float(a == y))
    out.n_explore, out.n_exploit = (n + 1) // 2, n // 2
    out.explore_steps, out.exploit_steps = out.n_explore, out.n_exploit
    out.exploit_optimal = [int(v) for v in out.exploit_outcome]
    out.macro, out.micro = int(x.pset_size()), int(x.pset_num())
    return out


def sgxcs_maze(model, task: MazeTask, n: int, exploit_learning: str = "none") -> Loop:
    act, learn, pc = model.act, model.learn, time.perf_counter
    learn_exploit, ga = exploit_mode(exploit_learning)
    obs, move, food = task.obs, task.move, task.food
    out = Loop()
    for p in range(n):
        explore = p % 2 == 0
        c = task.starts[p]
        steps = 0
        t0 = pc()
        x = obs[c]
        while True:
            a = act(x, explore)
            c = move[c][a]
            done = food[c]
            steps += 1
            nx = obs[c]
            if explore:
                learn(x, a, REWARD if done else 0.0, nx, done)
            elif learn_exploit:
                learn(x, a, REWARD if done else 0.0, nx, done, ga=ga)
            if done or steps >= MAZE_STEPS:
                break
            x = nx
        out.record_maze(explore, pc() - t0, steps, int(done and steps <= task.optimal[p]))
    out.macro, out.micro = model.size(), model.micro_size()
    return out


def xcsf_maze(x, task: MazeTask, n: int, exploit_learning: str = "none") -> Loop:
    pc = time.perf_counter
    learn_exploit, ea = exploit_mode(exploit_learning)
    greedy, restore = xcsf_greedy_ea(x)
    obsf, move, food = task.obsf, task.move, task.food
    init_trial, init_step, decision = x.init_trial, x.init_step, x.decision
    update, end_step, end_trial = x.update, x.end_step, x.end_trial
    out = Loop()
    for p in range(n):
        explore = p % 2 == 0
        c = task.starts[p]
        steps = 0
        t0 = pc()
        greedy_ea = ea and not explore
        if greedy_ea:
            greedy()
        init_trial()
        while True:
            init_step()
            a = decision(obsf[c], explore or greedy_ea)
            c = move[c][a]
            done = food[c]
            steps += 1
            if explore or learn_exploit:
                update(1.0 if done else 0.0, done)
            end_step()
            if done or steps >= MAZE_STEPS:
                break
        end_trial()
        if greedy_ea:
            restore()
        out.record_maze(explore, pc() - t0, steps, int(done and steps <= task.optimal[p]))
    out.macro, out.micro = int(x.pset_size()), int(x.pset_num())
    return out


def summarize(problem: Problem, loop: Loop, window: int = 1000) -> dict[str, Any]:
    last = loop.exploit_outcome[-window:]
    out: dict[str, Any] = {**loop.rates(), "explore_s": loop.explore_s,
                           "exploit_s": loop.exploit_s, "n_explore": loop.n_explore,
                           "n_exploit": loop.n_exploit, "explore_steps": loop.explore_steps,
                           "exploit_steps": loop.exploit_steps, "macro": loop.macro,
                           "micro": loop.micro}  # fmt: skip
    if problem.kind == "mux":
        out["exploit_accuracy_last"] = float(np.mean(last)) if last else None
    else:
        out["mean_steps_last"] = float(np.mean(last)) if last else None
        opt = loop.exploit_optimal[-window:]
        out["optimal_fraction_last"] = float(np.mean(opt)) if opt else None
        if loop.explore_s:
            out["explore_steps_per_s"] = loop.explore_steps / loop.explore_s
        if loop.exploit_s:
            out["exploit_steps_per_s"] = loop.exploit_steps / loop.exploit_s
    out["window"] = min(window, len(loop.exploit_outcome))
    return out
