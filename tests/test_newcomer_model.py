"""A newcomer's path, done: "add a task model" is one module, one line of the registry
(``experiments.run.build.MODELS``) and a config; and what ``sgxcs.protocols.Model`` gives such a
model by default, so that nothing probes it (and what every bundled model declares).
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from experiments.run import build as run_build
from experiments.run import config as cfg
from experiments.run.execute import execute
from experiments.run.trials import read_trials
from sgxcs.agent import AgentConfig, SociallyGuidedAgent
from sgxcs.contingency import CountContingency
from sgxcs.protocols import Contingency, Model, Prediction
from sgxcs.qtable import QTable
from sgxcs.xcs import XCS

#: File 1: the model's module (here in a temporary folder on sys.path). It writes only the core
#: of the protocol and ``to_dict``; everything else is Model's default.
NEWCOMER = '''
import numpy as np
from sgxcs.protocols import Model, Prediction


class Tally(Model):
    """A tabular model: the mean reward seen per (state, action), greedy when not exploring."""

    save_suffix = ".json"  # save() writes to_dict() as JSON

    def __init__(self, n_inputs, n_actions, seed):
        self.n_actions = n_actions
        self.rng = np.random.default_rng(seed)
        self.table = {}

    def _row(self, state):
        return self.table.setdefault(bytes(np.asarray(state, dtype=np.int8)),
                                     [[0.0, 0] for _ in range(self.n_actions)])

    def predict(self, state):
        values = np.array([s / n if n else 0.0 for s, n in self._row(state)])
        return Prediction(values, values.copy(), np.ones(self.n_actions, dtype=bool))

    def act(self, state, explore):
        if explore:
            return int(self.rng.integers(self.n_actions))
        return int(np.argmax(self.predict(state).system))

    def learn(self, state, action, reward, next_state, done, *, ga=True):
        self.learn_target(state, action, reward)

    def learn_target(self, state, action, target, *, experience=True, ga=False, weight=1.0):
        cell = self._row(state)[action]
        cell[0] += target
        cell[1] += 1

    def size(self):
        return len(self.table)

    def to_dict(self):
        return {"format": "tally", "rows": len(self.table)}


def build(params, n_inputs, n_actions, seed):
    if params:
        raise ValueError(f"the tally model takes no options; got {sorted(params)}")
    return Tally(n_inputs, n_actions, seed)
'''

#: The config that names it.
CONFIG = """
[run]
name = "buttons_tally"
env = "sgxcs/ButtonPress-v0"
problems = 40
headline = "convergence"
window = 5

[task]
model = "tally"

[teacher]
kind = "paper"

[social]
model = "tally"
"""


@pytest.fixture
def tally(tmp_path, monkeypatch):
    (tmp_path / "newcomer_tally.py").write_text(textwrap.dedent(NEWCOMER))
    monkeypatch.syspath_prepend(str(tmp_path))
    # File 2: the registry's one line, as a newcomer adds it to experiments/run/build.py
    monkeypatch.setitem(run_build.MODELS, "tally", "newcomer_tally:build")
    (tmp_path / "buttons_tally.toml").write_text(CONFIG)
    return tmp_path


def test_a_new_task_model_is_one_module_one_registry_line_and_a_config(tally):
    config = cfg.load(tally / "buttons_tally.toml")
    out = tally / "run"
    summary = execute(config, 0, out, progress=False)
    assert summary["problems"] == 40
    assert {"trials.csv", "summary.json", "task_model.json", "social_model.json",
            "contingency.json"} <= {p.name for p in out.iterdir()}  # fmt: skip
    saved = json.loads((out / "task_model.json").read_text())
    assert saved["format"] == "tally" and saved["rows"] > 0
    rows = read_trials(out / "trials.csv")
    assert len(rows) == 40 and rows[-1]["macro"] == rows[-1]["micro"] == saved["rows"]
    assert summary["headline"]["final_macro"] == saved["rows"]
    assert execute(config, 0, out, progress=False) == summary  # a rerun finds it complete


def test_an_unregistered_or_misconfigured_model_is_refused_by_name(tally):
    config = cfg.load(tally / "buttons_tally.toml", ["task.model=talley"])
    with pytest.raises(ValueError, match=r"model='talley': expected one of \[.*'tally'"):
        execute(config, 0, None, progress=False)
    config = cfg.load(tally / "buttons_tally.toml", ["task.width=3"])
    with pytest.raises(ValueError, match="takes no options"):
        execute(config, 0, None, progress=False)


# -- what Model gives by default -----------------------------------------------------------------


class Least(Model):
    """The abstract core only."""

    n_actions = 3

    def __init__(self):
        self.targets = []

    def predict(self, state):
        z = np.zeros(3)
        return Prediction(z, z, np.ones(3, dtype=bool))

    def act(self, state, explore):
        return 0

    def learn(self, state, action, reward, next_state, done, *, ga=True):
        pass

    def learn_target(self, state, action, target, *, experience=True, ga=False, weight=1.0):
        self.targets.append((action, target, experience, ga, weight))

    def size(self):
        return 3


def test_the_defaults_a_new_model_inherits(tmp_path):
    m = Least()
    assert isinstance(m, Model)
    assert m.sizes() == (3, 3) and m.micro_size() == 3 and m.capacity is None
    assert m.rules() == [] and m.save_suffix is None and m.weights_targets is False
    m.learn_targets(None, np.array([1.0, 2.0, 3.0]), np.array([True, False, True]),
                    experience=False, ga=True)  # fmt: skip
    assert m.targets == [(0, 1.0, False, True, 1.0), (2, 3.0, False, True, 1.0)]
    with pytest.raises(NotImplementedError, match="Least has no to_dict"):
        m.save(tmp_path / "m.json")
    with pytest.raises(NotImplementedError, match="Least cannot load"):
        m.load(tmp_path / "m.json")
    with pytest.raises(TypeError, match="abstract"):
        type("Half", (Model,), {"size": lambda self: 0})()


def test_the_agent_refuses_what_is_not_a_model_naming_what_it_lacks():
    class Duck:
        n_actions = 3

        def act(self, state, explore):
            return 0

    with pytest.raises(ValueError, match=r"task model Duck is not an sgxcs Model .*'learn'"):
        SociallyGuidedAgent(Duck())
    with pytest.raises(ValueError, match=r"contingency dict is not an sgxcs Contingency"):
        SociallyGuidedAgent(Least(), Least(), {})
    with pytest.raises(ValueError, match="bootstrap_weight=0.5: the task model Least"):
        SociallyGuidedAgent(Least(), Least(), CountContingency(), AgentConfig(bootstrap_weight=0.5))


def test_every_bundled_model_declares_what_it_has():
    xcs, q = XCS(4, 2, seed=0), QTable(4, 2)
    assert isinstance(xcs, Model) and isinstance(q, Model)
    assert (xcs.save_suffix, q.save_suffix) == (".json", ".json")
    assert xcs.weights_targets and q.weights_targets
    assert xcs.capacity == xcs.config.N and q.capacity is None
    assert type(xcs).sizes is not Model.sizes  # the XCS's own, in one call
    c = CountContingency()
    assert isinstance(c, Contingency) and c.to_dict()["format"] == "sgxcs.contingency"


def test_every_bundled_neural_model_declares_what_it_has():
    pytest.importorskip("torch")
    from neural.contingency import LearnedContingency
    from neural.dqn import DQN
    from neural.social import SocialMLP

    for m in (DQN(4, 2, seed=0), SocialMLP(4, 2, seed=0)):
        assert isinstance(m, Model) and m.save_suffix == ".pt"
        assert not m.weights_targets and m.capacity is None and m.rules() == []
        with pytest.raises(ValueError, match="weight=0.5"):
            m.learn_target(np.zeros(4), 0, 1.0, weight=0.5)
    c = LearnedContingency(4, seed=0)
    assert isinstance(c, Contingency) and c.to_dict()["format"].endswith(".snapshot")


def test_the_page_reads_rules_and_tables_through_the_protocol():
    from experiments.teach.view import contingency_table, social_rules

    assert social_rules(Least(), 5) == []
    c = CountContingency()
    assert contingency_table(c, 5) == []

    class Silent(Contingency):
        def observe(self, task_state, signal):
            pass

        def social_state(self, task_state):
            return None

        def knows(self, task_state):
            return False

    assert Silent().to_dict() is None and contingency_table(Silent(), 5) is None
