"""The benchmark problems and the problem sequences both systems see: the bit strings and start
cells that a bundled config's env draws for a seed (the sequence ``sgxcs run CONFIG --seed S``
sees), read from the env itself (its observations, answers, moves and optimal steps)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Problem:
    """One benchmark problem: a bundled config, its population size and default length."""

    name: str
    config: str
    N: int
    explore: int  # default number of explore (learning) problems; as many exploit ones
    kind: str  # "mux" or "maze"


PROBLEMS: dict[str, Problem] = {
    p.name: p
    for p in (
        Problem("mux6", "mux6", 400, 5000, "mux"),
        Problem("mux11", "mux11", 800, 20000, "mux"),
        Problem("mux20", "mux20", 2000, 30000, "mux"),
        Problem("woods2", "woods2", 800, 4000, "maze"),
    )
}


def problem_from_config(name: str) -> Problem:
    """A Problem for any bundled multiplexer or maze config, with the config's N and length."""
    from experiments.run import config as cfg

    config = cfg.load(name)
    kind = "mux" if config["run"]["headline"] == "mux" else "maze"
    env_id = config["run"]["env"]
    if kind == "maze" and "Maze" not in env_id and "Woods" not in env_id:
        raise ValueError(f"{name}: not a multiplexer or maze config")
    N = int(config.get("task", {}).get("N", 400))
    return Problem(name, name, N, config["run"]["problems"] // 2, kind)


@dataclass
class MuxTask:
    """Pre-generated multiplexer problems: bits (int8 for sgxcs, float64 for xcsf), answers."""

    X: np.ndarray
    Xf: np.ndarray
    Y: np.ndarray


@dataclass
class MazeTask:
    """A maze as lookup tables (cell index -> observation, move -> next cell) and the start
    cells of every problem, as the env's ``reset`` draws them."""

    obs: list[np.ndarray]  # int8 observation of each cell
    obsf: list[np.ndarray]  # the same as float64 (xcsf reads doubles)
    move: list[list[int]]  # move[cell][action] -> next cell
    food: list[bool]  # the cell is food (the problem ends there)
    starts: list[int]  # start cell of each problem
    optimal: list[int]  # fewest moves to food from each problem's start
    mean_optimal_steps: float


def env_seed(seed: int) -> int:
    """The env seed ``sgxcs run --seed seed`` uses (so the bench sees the run's problems)."""
    from experiments.run.build import component_seeds

    return component_seeds(seed)["env"]


def task_seed(seed: int) -> int:
    from experiments.run.build import component_seeds

    return component_seeds(seed)["task"]


def make_env(config: dict[str, Any]):
    """The config's env, unwrapped, built as ``sgxcs run`` builds it (its id resolved against
    the registry only: :func:`experiments.run.build.make_env`)."""
    from experiments.run.build import make_env as build_env

    return build_env(config["run"]["env"], dict(config.get("env", {}))).unwrapped


def mux_task(config: dict[str, Any], n_problems: int, seed: int) -> MuxTask:
    """The bit strings the config's multiplexer env draws for ``seed``, and its answers."""
    env = make_env(config)
    X = np.empty((n_problems, env.n_bits), dtype=np.int8)
    Y = np.empty(n_problems, dtype=np.int64)
    for i in range(n_problems):
        X[i] = env.reset(seed=env_seed(seed) if i == 0 else None)[0]
        Y[i] = env.answer
    return MuxTask(X, np.ascontiguousarray(X, dtype=np.float64), Y)


def maze_task(config: dict[str, Any], n_problems: int, seed: int) -> MazeTask:
    """Woods2 (or any MazeEnv config) as tables, with the starts its env draws for ``seed``."""
    env = make_env(config)
    cells = list(env.empty_cells) + list(env.grid.food_cells)
    index = {c: i for i, c in enumerate(cells)}
    obs = [env.observation_at(c) for c in cells]
    move = [[index[env.grid.move(c, a)] for a in range(env.action_space.n)] for c in cells]
    food_cells = set(env.grid.food_cells)
    food = [c in food_cells for c in cells]
    starts, optimal = [], []
    for i in range(n_problems):
        _, info = env.reset(seed=env_seed(seed) if i == 0 else None)
        starts.append(index[env.position])
        optimal.append(int(info["optimal_steps"]))
    return MazeTask(obs, [o.astype(np.float64) for o in obs], move, food, starts, optimal,
                    env.mean_optimal_steps)  # fmt: skip


def bench_config(problem: Problem, n_problems: int) -> dict[str, Any]:
    from experiments.run import config as cfg

    # the raw loops' protocol: exploit problems learn nothing (the configs' own may differ)
    overrides = [f"run.problems={n_problems}", f"task.N={problem.N}", 'run.exploit_learning="none"']
    return cfg.load(problem.config, overrides)
