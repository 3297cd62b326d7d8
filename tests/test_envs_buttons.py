"""The paper's button-pressing task."""

import gymnasium as gym
import numpy as np
import pytest

from envs.buttons import ButtonPressEnv

PRESS = 0


def gaze_at(button: int) -> int:
    return button + 1


def test_spaces():
    env = ButtonPressEnv()
    assert env.action_space == gym.spaces.Discrete(6)
    assert env.observation_space == gym.spaces.MultiDiscrete([5, 5, 5])
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.int64 and obs.shape == (3,)


def test_seeded_reset_is_reproducible():
    a, b = ButtonPressEnv(), ButtonPressEnv()
    for _ in range(3):
        obs_a, info_a = a.reset(seed=42)
        obs_b, info_b = b.reset(seed=42)
        assert obs_a.tolist() == obs_b.tolist() and info_a == info_b
    assert a.colours.tolist() == b.colours.tolist()
    assert a.shapes.tolist() == b.shapes.tolist()
    for _ in range(20):
        assert a.reset()[0].tolist() == b.reset()[0].tolist()


def test_buttons_fixed_until_a_new_seed():
    env = ButtonPressEnv()
    env.reset(seed=1)
    colours, shapes = env.colours.tolist(), env.shapes.tolist()
    assert sorted(colours) == sorted(shapes) == list(range(5))
    targets, gazes = set(), set()
    for _ in range(200):
        _, info = env.reset()
        assert env.colours.tolist() == colours and env.shapes.tolist() == shapes
        targets.add(info["target"])
        gazes.add(info["gaze"])
    assert targets == gazes == set(range(5))
    layouts = set()
    for seed in range(10):
        env.reset(seed=seed)
        layouts.add((tuple(env.colours), tuple(env.shapes)))
    assert len(layouts) > 1  # a new seed lays the buttons out again


def test_observation_and_info():
    env = ButtonPressEnv()
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        t, g = info["target"], info["gaze"]
        assert (t, g) == (env.target, env.gaze)
        assert obs.tolist() == [env.colours[t], env.shapes[t], g]
        assert env.button_of(obs[0], obs[1]) == t
        assert info["optimal_steps"] == (1 if g == t else 2)


def test_press_target_wins():
    env = ButtonPressEnv()
    env.reset(seed=3)
    t = env.target
    obs, reward, terminated, truncated, info = env.step(gaze_at(t))
    assert (reward, terminated, truncated) == (0.0, False, False)
    assert obs[2] == t and env.gaze == t
    assert info == {"success": False, "target": t, "gaze": t}
    _, reward, terminated, truncated, info = env.step(PRESS)
    assert (reward, terminated, truncated) == (1000.0, True, False)
    assert info == {"success": True, "target": t, "gaze": t}


def test_wrong_press_loses():
    env = ButtonPressEnv()
    env.reset(seed=3)
    wrong = (env.target + 1) % 5
    env.step(gaze_at(wrong))
    _, reward, terminated, _, info = env.step(PRESS)
    assert (reward, terminated, info["success"], info["gaze"]) == (-1000.0, True, False, wrong)


def test_gazing_moves_the_gaze_and_gives_nothing():
    env = ButtonPressEnv(n_buttons=3)
    env.reset(seed=0)
    for button in (2, 0, 1, 1):
        obs, reward, terminated, _, info = env.step(gaze_at(button))
        assert (obs[2], env.gaze, info["gaze"], reward, terminated) == (
            button,
            button,
            button,
            0.0,
            False,
        )


def test_time_limit_10_through_make():
    env = gym.make("sgxcs/ButtonPress-v0")
    env.reset(seed=0)
    for step in range(1, 11):
        _, _, terminated, truncated, _ = env.step(gaze_at(step % 5))
        assert not terminated
        assert truncated == (step == 10)


def test_ansi_render():
    env = ButtonPressEnv(render_mode="ansi")
    env.reset(seed=5)
    text = env.render()
    assert isinstance(text, str)
    lines = text.splitlines()
    assert len(lines) == 5
    assert "[target]" in lines[env.target] and "gaze" in lines[env.gaze]
    assert ButtonPressEnv().render() is None


def test_bad_input_refused():
    with pytest.raises(ValueError, match="n_buttons=1 is not valid; expected an integer >= 2"):
        ButtonPressEnv(n_buttons=1)
    env = ButtonPressEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    with pytest.raises(RuntimeError, match="reset"):
        _ = env.target
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action=6"):
        env.step(6)
    c = env.colours[0]
    other_shape = env.shapes[1]
    with pytest.raises(ValueError, match="no button has colour"):
        env.button_of(c, other_shape)
