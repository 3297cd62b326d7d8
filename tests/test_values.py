"""envs.values: Q* by value iteration over an env's own transitions, checked by hand."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the sgxcs/ envs)
from envs.buttons import ButtonPressEnv
from envs.mazes import MazeEnv
from envs.values import Transitions, solve, solve_transitions

#: Two empty cells and food in a walled corridor: (1,1) (1,2) F(1,3).
CORRIDOR = ("OOOOO", "O..FO", "OOOOO")
E, W, NE = 2, 6, 1


def corridor(slip: float = 0.0) -> MazeEnv:
    env = MazeEnv(CORRIDOR, slip=slip)
    env.reset(seed=0)
    return env


def test_corridor_q_star_by_hand():
    v = solve(corridor(), gamma=0.5)
    a, b = v.index[(1, 1)], v.index[(1, 2)]
    # (1,2): east eats (1000); a blocked move stays (0.5 x 1000); west goes to (1,1) (0.5 x 500)
    assert v.q[b, E] == 1000.0
    assert v.q[b, NE] == 500.0
    assert v.q[b, W] == 250.0
    # (1,1): east reaches (1,2) (0.5 x 1000); blocked moves stay (0.5 x 500)
    assert v.q[a, E] == 500.0
    assert v.q[a, W] == 250.0
    assert v.v.tolist() == [500.0, 1000.0]
    assert v.optimal[b].tolist() == [a_ == E for a_ in range(8)]
    assert v.reward[b, E] == 1000.0 and v.reward[a, E] == 0.0


def test_corridor_with_slips_by_hand():
    # from (1,2) east eats with 0.8 and slips NE / SE (walls: stays) with 0.1 each:
    # V = 0.8 x 1000 + 0.2 x 0.5 x V  ->  V = 800 / 0.9
    v = solve(corridor(slip=0.2), gamma=0.5)
    b = v.index[(1, 2)]
    assert v.v[b] == pytest.approx(800 / 0.9, rel=1e-10)
    assert v.q[b, E] == pytest.approx(800 / 0.9, rel=1e-10)
    assert v.reward[b, E] == pytest.approx(800.0)
    assert v.optimal[b, E] and v.optimal[b].sum() == 1


def test_state_of_follows_the_env():
    env = gym.make("sgxcs/Maze5-v0")
    env.reset(seed=3, options={"start": (1, 1)})
    v = solve(env, 0.71)
    assert v.transitions.states[v.state_of(env)] == (1, 1)
    env.step(E)
    assert v.transitions.states[v.state_of(env)] == (1, 2)


@pytest.mark.parametrize("name", ["Woods1", "Woods2", "Maze4", "Maze5", "Maze6"])
def test_maze_v_star_is_gamma_to_the_distance(name):
    env = gym.make(f"sgxcs/{name}-v0")
    env.reset(seed=0)
    gamma = 0.71
    v = solve(env, gamma)
    task = env.unwrapped
    d = np.array([task.optimal_steps_from(c) for c in v.transitions.states])
    np.testing.assert_allclose(v.v, 1000.0 * gamma ** (d - 1), rtol=1e-12)
    assert len(v.transitions.starts) == len(task.empty_cells)


def test_button_task_q_star_by_hand():
    env = ButtonPressEnv(3)
    env.reset(seed=0)
    v = solve(env, 0.7)
    t = 1
    on, off = v.index[(t, t)], v.index[(t, 0)]
    assert v.q[on, 0] == 1000.0 and v.q[off, 0] == -1000.0
    assert v.q[off, 1 + t] == 700.0  # gaze at the target, then press
    assert v.q[off, 1 + 2] == pytest.approx(
        490.0, rel=1e-12
    )  # gaze elsewhere, then at the target, then press
    assert v.optimal[off].tolist() == [False, False, True, False]
    obs = v.transitions.observations[on]
    assert obs.tolist() == [env.colours[t], env.shapes[t], t]


def test_button_task_with_slips_by_hand():
    # 3 buttons, p = 0.3: pressing while gazing at the middle button (1, the target) presses 0
    # or 2 with 0.15 each: Q = 0.7 x 1000 - 0.3 x 1000 = 400
    env = ButtonPressEnv(3, slip=0.3)
    env.reset(seed=0)
    v = solve(env, 0.7)
    assert v.q[v.index[(1, 1)], 0] == pytest.approx(400.0)
    # at an end button (0) the only neighbour is 1
    assert v.q[v.index[(0, 0)], 0] == pytest.approx(400.0)
    out = dict(((j, r), p) for p, j, r in v.transitions.outcomes[v.index[(1, 0)]][1 + 0])
    assert out == {
        (v.index[(1, 0)], 0.0): pytest.approx(0.7),
        (v.index[(1, 1)], 0.0): pytest.approx(0.3),
    }


def test_bad_transitions_and_gamma_refused():
    obs = (np.zeros(1),)
    with pytest.raises(ValueError, match="summing to 1"):
        Transitions(("s",), obs, (0,), ((((0.5, -1, 1.0),),),))
    with pytest.raises(ValueError, match="starts"):
        Transitions(("s",), obs, (3,), ((((1.0, -1, 1.0),),),))
    good = Transitions(("s",), obs, (0,), ((((1.0, -1, 1.0),),),))
    with pytest.raises(ValueError, match="gamma"):
        solve_transitions(good, 1.0)
    assert solve_transitions(good, 0.9).q.tolist() == [[1.0]]
