"""Slips (``slip`` of the button task and the mazes): their frequencies, p = 0 drawing nothing,
the optimum under slips, and the refusal of a bad value."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the sgxcs/ envs)
from envs.buttons import PRESS, ButtonPressEnv
from envs.mazes import MazeEnv
from experiments.cli import main

OPEN = ("FOOOO", "O...O", "O...O", "O...O", "OOOOO")  # food in a corner, an open 3x3 room
TRIES = 20_000


def frequencies(landings: list, keys: list) -> dict:
    return {k: landings.count(k) / len(landings) for k in keys}


def within(freq: float, p: float) -> bool:
    return abs(freq - p) <= 4 * np.sqrt(p * (1 - p) / TRIES)  # 4 standard deviations


def test_maze_slip_turns_the_move_45_degrees_left_or_right():
    env = MazeEnv(OPEN, slip=0.3)
    env.reset(seed=1)
    landings = []
    for _ in range(TRIES):
        env.reset(options={"start": (2, 2)})
        _obs, _r, _t, _tr, info = env.step(4)  # S
        landings.append(env.position)
        assert info["slipped"] == (env.position != (3, 2))
    f = frequencies(landings, [(3, 2), (3, 1), (3, 3)])
    assert within(f[(3, 2)], 0.7) and within(f[(3, 1)], 0.15) and within(f[(3, 3)], 0.15)
    assert sum(f.values()) == 1.0


def test_button_slip_lands_on_a_neighbouring_button():
    env = ButtonPressEnv(5, slip=0.4)
    env.reset(seed=2)
    middle, end = [], []
    for _ in range(TRIES):
        env.step(1 + 2)  # gaze at the middle button
        middle.append(env.gaze)
        env.step(1 + 0)  # and at the end one (its only neighbour is button 1)
        end.append(env.gaze)
    f, g = frequencies(middle, [2, 1, 3]), frequencies(end, [0, 1])
    assert within(f[2], 0.6) and within(f[1], 0.2) and within(f[3], 0.2) and sum(f.values()) == 1
    assert within(g[0], 0.6) and within(g[1], 0.4) and sum(g.values()) == 1


def test_a_slipped_press_presses_a_neighbour():
    env = ButtonPressEnv(3, slip=1.0)
    env.reset(seed=0)
    env._target, env._gaze = 1, 1
    _obs, reward, terminated, _tr, info = env.step(PRESS)
    assert terminated and reward == -1000.0 and info["slipped"] and not info["success"]
    env._target, env._gaze = 1, 0  # the end button's only neighbour is the target
    assert env.step(PRESS)[1] == 1000.0


@pytest.mark.parametrize("make", [lambda: ButtonPressEnv(5), lambda: MazeEnv("Maze5")])
def test_slip_zero_draws_nothing(make):
    env = make()
    env.reset(seed=3)
    before = env.np_random.bit_generator.state
    for a in (1, 2, 3):  # gazes / moves: no problem ends
        env.step(a)
    assert env.np_random.bit_generator.state == before


def test_slip_draws_from_the_envs_seed():
    def path(seed):
        env = MazeEnv("Maze5", slip=0.25)
        env.reset(seed=seed, options={"start": (7, 1)})
        out = []
        for a in [0, 1, 2, 3] * 5:
            env.step(a)
            out.append(env.position)
        return out

    assert path(1) == path(1)
    assert path(1) != path(2)


def test_the_optimum_under_slips():
    assert MazeEnv("Maze5").mean_optimal_steps == pytest.approx(166 / 36)
    slippery = MazeEnv("Maze5", slip=0.2)
    slippery.reset(seed=0)
    assert slippery.mean_optimal_steps > 166 / 36
    b = ButtonPressEnv(5, slip=0.1)
    b.reset(seed=0)
    # gaze slips only cost steps; a press lands on a neighbour (a wrong press) with 0.1
    assert b.mean_optimal_reward == pytest.approx(0.9 * 1000 - 0.1 * 1000)


@pytest.mark.parametrize("value", [-0.1, 1.5, "often", None])
def test_bad_slip_refused_by_name(value):
    for make in (ButtonPressEnv, MazeEnv):
        with pytest.raises(ValueError, match="slip"):
            make(slip=value)


@pytest.mark.parametrize("config", ["buttons_xcs", "maze5"])
def test_cli_refuses_a_bad_slip_with_exit_2(tmp_path, capsys, config):
    out = tmp_path / "out"
    code = main(["run", config, "--out", str(out), "--quiet", "--set", "env.slip=2"])
    assert code == 2
    assert "slip" in capsys.readouterr().err
    assert not (out / "trials.csv").exists()


def test_registered_envs_take_slip():
    env = gym.make("sgxcs/ButtonPress-v0", slip=0.2)
    assert env.unwrapped.slip == 0.2
