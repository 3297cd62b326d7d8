"""Issue 9, property: random configs (bundled ones, or files written from random lines) and
random overrides thrown at ``sgxcs run`` through the CLI end in exit 0 (a complete, verified
run whose models load back) or exit 2 (one line naming what is wrong), never a traceback, never
a hang, never a file under a final name left by a failed run.

Each command line runs in a forked child of one warm process (``cli_sandbox.py``) under a time
limit; a bounded number of examples keeps the test to some seconds, the same examples every
time. Set ``SGXCS_PROPERTY_EXAMPLES`` for a longer, random search (``--hypothesis-seed``).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest
from cli_sandbox import Sandbox
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.run import config as cfg
from experiments.run import folder as runfolder
from sgxcs.xcs import XCS

HERE = Path(__file__).resolve().parent
EXAMPLES = int(os.environ.get("SGXCS_PROPERTY_EXAMPLES", "40"))
SEARCH = "SGXCS_PROPERTY_EXAMPLES" in os.environ
TIMEOUT_S = 300.0  # a hang; a legitimate example takes well under a second on an idle machine
FINAL = ("trials.csv", "summary.json", "task_model.json", "social_model.json", "contingency.json")
CONFIGS = sorted(p.stem for p in cfg.CONFIG_DIR.glob("*.toml"))

#: Values as one would type them after ``--set key=``: good ones, bad ones, extreme ones.
VALUES = st.one_of(
    st.integers(-3, 40).map(str),
    st.sampled_from([
        "0.5", "1.7", "-0.1", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "true",
        "false", "1e-12", '"abc"', "abc", "''", "[1, 2]", "[]", "{a = 1}", "2000", "100000",
        '"sgxcs/Nope-v0"', '"CartPole-v1"', '"sgxcs/Woods2-v0"', '"sgxcs/ButtonPress-v0"',
        '"sgxcs/Mux11-v0"', "xcs", "qtable", "dqn", "mlp", "counts", "learned", "paper",
        "task_state", "silent", "none", "najar2015", "butz_wilson", "tournament", "Maze4",
        "reward", "qvalue", "system", "ansi", "human",
    ]),
)  # fmt: skip
#: Keys whose large values mean a long run (not a hang): small or bad values only.
LENGTHS = st.tuples(
    st.sampled_from(["run.problems", "env.max_episode_steps"]),
    st.one_of(st.integers(-3, 40).map(str), st.sampled_from(["abc", "1.7", "true", "nan"])),
)
KEYS = st.sampled_from([
    "run.window", "run.headline", "run.exploit_learning", "run.env", "run.foo", "run.name",
    "env.n_bits", "env.n_buttons", "env.layout", "env.toroidal", "env.render_mode", "env.foo",
    "task.N", "task.model", "task.preset",
    "task.p_hash", "task.beta", "task.theta_mna", "task.gamma", "task.p_init", "task.epsilon0",
    "task.selection", "task.tournament_size", "task.theta_ga", "task.hidden", "task.lr",
    "task.alpha", "task.q_init", "task.foo",
    "social.N", "social.model", "social.theta_mna", "social.p_init", "teacher.kind",
    "teacher.engagement", "teacher.consistency", "teacher.budget", "teacher.inverted",
    "teacher.ask_for_help", "teacher.foo", "contingency.model", "contingency.foo",
    "agent.social_mode", "agent.gamma", "agent.bootstrap_ga", "agent.bootstrap_prediction",
    "agent.foo", "bogus.x", "task", "run.problems.x",
])  # fmt: skip


#: Lines of a config file written from scratch: sections, keys, junk, tables in odd places.
TOML_LINES = st.sampled_from([
    "[run]", 'env = "sgxcs/Mux6-v0"', 'env = "sgxcs/ButtonPress-v0"', 'env = "sgxcs/Woods2-v0"',
    "problems = 10", "problems = 0", 'headline = "maze"', "window = 2", "[task]", "[social]",
    'model = "xcs"', 'model = "qtable"', "N = 5", "N = 400", "[teacher]", 'kind = "paper"',
    'kind = "task_state"', "[contingency]", "[agent]", "[env]", "n_buttons = 3", "run = 3",
    "[task.sub]", "x = 1", "[[agent]]", "garbage ===", "[bogus]", 'preset = "najar2015"',
])  # fmt: skip
CONFIG_FILES = st.lists(TOML_LINES, max_size=12).map(lambda lines: "\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def sandbox():
    box = Sandbox(TIMEOUT_S)
    yield box.run
    box.close()


@settings(
    max_examples=EXAMPLES,
    deadline=None,  # the sandbox's time limit stands in for it, and kills a hang
    derandomize=not SEARCH,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    config=st.one_of(st.sampled_from(CONFIGS), CONFIG_FILES),
    problems=st.integers(1, 30),
    overrides=st.lists(st.one_of(st.tuples(KEYS, VALUES), LENGTHS), max_size=4),
    seed=st.sampled_from([0, 1, 7, -1]),
)
def test_random_configs_exit_0_or_2_never_a_traceback_or_a_hang(
    sandbox, config, problems, overrides, seed
):
    with tempfile.TemporaryDirectory(prefix="sgxcs-prop-") as tmp:
        folder = Path(tmp)
        out = folder / "out"
        if config not in CONFIGS:  # the text of a config file written from scratch
            (folder / "config.toml").write_text(config)
            config = str(folder / "config.toml")
        argv = ["run", config, "--seed", str(seed), "--out", str(out), "--quiet", "--json",
                "--set", f"run.problems={problems}"]  # fmt: skip
        for key, value in overrides:
            argv += ["--set", f"{key}={value}"]
        r = sandbox(argv, folder)
        shown = f"sgxcs {' '.join(argv)}\nrc={r['rc']}\nstderr:\n{r['stderr']}"
        assert not r["timed_out"], f"hang (killed after {TIMEOUT_S} s): {shown}"
        assert "Traceback" not in r["stderr"], shown
        assert r["rc"] in (0, 2), shown
        if r["rc"] == 2:
            lines = r["stderr"].strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("sgxcs: error: "), shown
            if out.exists():
                left = [n for n in FINAL if (out / n).exists()]
                assert not left, f"a failed run left {left}: {shown}"
        else:
            printed = json.loads(r["stdout"])
            assert printed["out"] == str(out), shown
            summary = json.loads((out / "summary.json").read_text())
            check = runfolder.verify(out, summary["config"], seed)
            assert check.status == "ok", (check.why, shown)
            assert summary["problems"] == summary["config"]["run"]["problems"]
            assert not (out / runfolder.PARTIAL).exists(), shown
            for name in ("task_model.json", "social_model.json"):  # every model loads back
                path = out / name
                if path.exists() and json.loads(path.read_text()).get("format") == "sgxcs.xcs":
                    XCS.from_file(path)
