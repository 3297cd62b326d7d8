"""One place per fact: teacher kinds in a registry (``envs.teacher.TEACHERS``), envs supplying
their own encoders, the Contingency protocol's ``knows`` (asked by the agent), the CLI's
subcommands registered one way."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import envs
from envs import teacher as teachers
from envs.encoding import BinaryEncoder, SignalEncoder, TaskStateEncoder
from experiments import cli
from experiments.run import build
from experiments.run import config as cfg
from sgxcs.agent import SociallyGuidedAgent
from sgxcs.contingency import CountContingency
from sgxcs.protocols import Contingency


def test_the_config_accepts_exactly_the_registered_teacher_kinds():
    assert cfg.TEACHER_KINDS == ("none", *teachers.TEACHERS)
    assert set(teachers.TEACHERS) == {"paper", "task_state", "silent", "recorded", "oracle"}


def test_a_registered_kind_is_one_line(monkeypatch):
    def loud(env, options, seed, encode_state):
        return teachers.TaskStateTeacher(), encode_state

    monkeypatch.setitem(teachers.TEACHERS, "loud", f"{__name__}:_loud")
    globals()["_loud"] = loud
    t, encode = teachers.build_teacher("loud", gym.make("sgxcs/ButtonPress-v0"), {}, 0, None)
    assert isinstance(t, teachers.TaskStateTeacher) and encode is None


def test_teacher_options_are_checked_by_name():
    env = gym.make("sgxcs/ButtonPress-v0")
    with pytest.raises(ValueError, match=r"unknown teacher option\(s\) \['engagment'\]"):
        teachers.build_teacher("paper", env, {"engagment": 0.5}, 0, None)
    with pytest.raises(ValueError, match="takes no options"):
        teachers.build_teacher("silent", env, {"budget": 3}, 0, None)
    with pytest.raises(ValueError, match="expected one of"):
        teachers.build_teacher("shouty", env, {}, 0, None)
    t, encode = teachers.build_teacher("paper", env, {"engagement": 0.5}, 7, None)
    assert t.engagement == 0.5 and isinstance(encode, SignalEncoder) and encode.n_bits == 7


def test_every_env_supplies_its_state_encoder():
    for env_id in envs.ENV_IDS:
        env = gym.make(env_id)
        enc = build.state_encoder(env)
        obs, _ = env.reset(seed=0)
        bits = enc(obs)
        assert bits.dtype == np.int8 and bits.shape == (enc.n_bits,)
        want = TaskStateEncoder if "Button" in env_id else BinaryEncoder
        assert isinstance(enc, want)


def test_the_agent_asks_the_contingency_whether_it_knows():
    class Counting(CountContingency):
        asked = 0

        def knows(self, task_state):
            Counting.asked += 1
            return super().knows(task_state)

        def social_state(self, task_state):  # knows must not go through this
            raise AssertionError("knows() asked social_state")

    c = Counting()
    assert isinstance(c, Contingency) and isinstance(CountContingency(), Contingency)
    config = cfg.load("buttons_sgxcs", ["run.problems=2"])
    run = build.build(config, 0)
    agent = SociallyGuidedAgent(run.agent.task_model, run.agent.social_model, c)
    s = np.zeros(15, dtype=np.int8)
    assert agent.knows(s) is False and Counting.asked == 1
    CountContingency.observe(c, s, (1, 0))
    assert agent.knows(s) is True


def test_every_command_is_registered_through_the_module_list():
    sub = cli.parser()._subparsers._group_actions[0]
    assert {"run", "reproduce", "compare", "figures", "sweep", "bench"} <= set(sub.choices)
    for name, p in sub.choices.items():  # each one's function lives in a listed module
        module = p.get_default("func").__module__
        assert any(module == m or module.startswith(m + ".") for m in cli.COMMANDS), name


def test_table_1_is_read_from_the_preset_and_the_env(monkeypatch):
    from experiments.paper import table1 as parameters
    from sgxcs import config as xcs_config

    values = dict(zip((f for _, _, f in parameters.TABLE1), parameters.paper_values()))
    assert values["N"] == "2000" and values["p_hash"] == "0.3" and values[None] == "10"
    changed = dict(xcs_config.PRESETS["najar2015"], N=1234)
    monkeypatch.setitem(xcs_config.PRESETS, "najar2015", changed)
    assert parameters.paper_values()[0] == "1234"


def test_the_table_2_check_reads_the_signal_layout_from_the_encoder():
    from envs.encoding import HEAD_BITS, n_buttons_of_signal
    from experiments.paper import table2

    assert (table2.NOD, table2.SHAKE) == (HEAD_BITS["nod"], HEAD_BITS["shake"])
    assert n_buttons_of_signal(SignalEncoder(5).n_bits) == 5
    with pytest.raises(ValueError, match="signal bits"):
        n_buttons_of_signal(2)
