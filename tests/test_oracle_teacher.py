"""The oracle teacher (envs/oracle.py): its signals on hand-picked states, its encoding, the
paper's teacher's options on it, its refusals, and its runs' determinism."""

from __future__ import annotations

import gymnasium as gym
import pytest

import envs  # noqa: F401  (registers the sgxcs/ envs)
from envs.buttons import ButtonPressEnv
from envs.mazes import MazeEnv
from envs.oracle import OracleSignalEncoder, OracleTeacher
from envs.signals import NOD, SHAKE, Signal
from envs.teacher import TEACHERS, Teacher, build_teacher
from experiments.cli import main

N, NE, E, SE, S, SW, W, NW = range(8)
#: A walled 3x3 room with food in its bottom-right corner (3, 3).
ROOM = ("OOOOO", "O...O", "O...O", "O..FO", "OOOOO")


def oracle_at(layout, cell, **options):
    env = MazeEnv(layout)
    obs, _ = env.reset(seed=0, options={"start": cell})
    return OracleTeacher(env, seed=0, **options), env, obs


@pytest.mark.parametrize(
    "cell, expected",
    [
        ((2, 2), Signal(NOD, SE)),  # food one move away, by SE only
        ((2, 3), Signal(NOD, S)),
        ((1, 1), Signal(SHAKE, SE)),  # two moves, SE then SE: the only shortest path
        ((1, 3), Signal(SHAKE, 8)),  # S then S, or SW then SE: no opinion
        ((1, 2), Signal(SHAKE, 8)),  # S then SE, or SE then S
    ],
)
def test_signals_on_hand_picked_maze_states(cell, expected):
    teacher, _env, obs = oracle_at(ROOM, cell)
    assert teacher.no_opinion == 8
    assert teacher.signal(obs) == expected
    assert teacher.signals_given == 1


def test_the_teacher_follows_the_env_state():
    teacher, env, obs = oracle_at(ROOM, (1, 1))
    assert teacher.signal(obs) == Signal(SHAKE, SE)
    obs, *_ = env.step(SE)
    assert teacher.signal(obs) == Signal(NOD, SE)


def test_on_the_button_task_the_head_is_the_papers_and_the_pointing_one_action_further():
    env = ButtonPressEnv(5)
    env.reset(seed=4)
    oracle, paper = OracleTeacher(env, seed=0), Teacher.for_env(env)
    for t in range(5):
        for g in range(5):
            env._target, env._gaze = t, g
            obs = env._observation()
            o, p = oracle.correct_signal(obs), paper.correct_signal(obs)
            assert o.head == p.head == (NOD if g == t else SHAKE)
            assert p.pointing == t
            assert o.pointing == (0 if g == t else 1 + t)  # press, or gaze at the target


def test_encoding_head_bits_and_one_hot_pointing_none_for_no_opinion():
    enc = OracleSignalEncoder(9)
    assert enc.n_bits == 2 + 8
    assert enc(Signal(NOD, 3)).tolist() == [1, 0, 0, 0, 0, 1, 0, 0, 0, 0]
    assert enc(Signal(SHAKE, 8)).tolist() == [0, 1] + [0] * 8
    for sig in (Signal(NOD, 3), Signal(SHAKE, 8), Signal(SHAKE, 0)):
        assert enc.decode(enc(sig)) == sig
    with pytest.raises(ValueError, match="pointing"):
        enc(Signal(NOD, 9))


def test_consistency_zero_flips_the_head_and_points_elsewhere():
    teacher, _env, obs = oracle_at(ROOM, (2, 2), consistency=0.0)
    seen = set()
    for _ in range(200):
        sig = teacher.signal(obs)
        assert sig.head == SHAKE and sig.pointing != SE
        seen.add(sig.pointing)
    assert seen == set(range(9)) - {SE}  # uniform over the other pointings, no opinion included


def test_engagement_inverted_budget_and_ask_for_help():
    teacher, _env, obs = oracle_at(ROOM, (2, 2), engagement=0.0)
    assert teacher.signal(obs) is None and teacher.signals_given == 0
    teacher, _env, obs = oracle_at(ROOM, (2, 2), inverted=True)
    assert teacher.signal(obs) == Signal(SHAKE, SE)
    teacher, _env, obs = oracle_at(ROOM, (2, 2), budget=2)
    assert [teacher.signal(obs) is None for _ in range(3)] == [False, False, True]
    teacher, _env, obs = oracle_at(ROOM, (2, 2), ask_for_help=True)
    assert teacher.signal(obs, contingency_knows=True) is None
    assert teacher.signal(obs, contingency_knows=False) == Signal(NOD, SE)


def test_half_engagement_draws_from_the_teachers_seed():
    def stream(seed):
        env = gym.make("sgxcs/Maze5-v0")
        obs, _ = env.reset(seed=0)
        teacher, _ = build_teacher("oracle", env, {"engagement": 0.5, "consistency": 0.7}, seed,
                                   None)  # fmt: skip
        return [teacher.signal(obs) for _ in range(50)]

    assert stream(3) == stream(3)
    assert stream(3) != stream(4)


def test_registered_and_bad_options_refused_by_name():
    assert TEACHERS["oracle"] == "envs.oracle:oracle_teacher"
    env = gym.make("sgxcs/Maze5-v0")
    with pytest.raises(ValueError, match="bogus"):
        build_teacher("oracle", env, {"bogus": 1}, 0, None)
    with pytest.raises(ValueError, match="gamma"):
        build_teacher("oracle", env, {"gamma": 1.0}, 0, None)
    with pytest.raises(ValueError, match="engagement"):
        build_teacher("oracle", env, {"engagement": 2.0}, 0, None)
    with pytest.raises(ValueError, match="transitions"):
        build_teacher("oracle", gym.make("sgxcs/Mux6-v0"), {}, 0, None)


@pytest.mark.parametrize(
    "override, named",
    [
        ("teacher.gamma=1.5", "gamma"),
        ("teacher.foo=1", "foo"),
        ("teacher.consistency=-1", "consistency"),
    ],  # fmt: skip
)
def test_cli_refuses_bad_oracle_options_with_exit_2(tmp_path, capsys, override, named):
    out = tmp_path / "out"
    code = main(["run", "maze5_sgxcs_terminal", "--out", str(out), "--quiet", "--set", override])
    assert code == 2
    assert named in capsys.readouterr().err
    assert not (out / "trials.csv").exists()


def test_same_config_and_seed_give_the_same_trials(tmp_path):
    args = ["--set", "run.problems=40", "--set", "teacher.engagement=0.6", "--set",
            "teacher.consistency=0.8", "--set", "env.slip=0.1", "--quiet"]  # fmt: skip
    for name in ("a", "b"):
        assert main(["run", "maze5_sgxcs_qvalue", "--seed", "5", "--out", str(tmp_path / name),
                     *args]) == 0  # fmt: skip
    a, b = ((tmp_path / n / "trials.csv").read_bytes() for n in "ab")
    assert a == b
    assert int(a.decode().strip().splitlines()[-1].split(",")[-1]) > 0  # the teacher signalled
