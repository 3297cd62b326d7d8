"""Issue 20, rows 7, 13 and 12 (bench): data never names code, and every loader refuses bad values.

- An env id or a model name read from data (a config, a session, a recording) resolves against
  the registered names only: a ``module:Name-v0`` id is refused and the module never imported.
- A model file (XCS, Q-table, DQN, social MLP, learned contingency) edited by hand either loads
  into a model that then works, or is refused with a ValueError naming the file: the property
  tests mutate one field of a real saved file to a hostile value.
- ``sgxcs bench``'s output paths are checked before any work, and ``--learning``'s stored rows
  are checked field by field.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.cli import main
from experiments.run.build import build_model, env_spec, make_env
from sgxcs import XCS, XCSConfig
from sgxcs.qtable import QTable

ROOT = Path(__file__).resolve().parents[1]
#: Values a hand-edited file may hold where a number, a string or a table was written.
HOSTILE = [2**63, 2**64, -1, 10**30, 10**400, 1e308, -1e308, float("nan"), float("inf"),
           "x", None, [], {}, True, 1.5, 2**62, [[[[1]]]], "0" * 5000]  # fmt: skip
SETTINGS = settings(
    max_examples=60, derandomize=True, deadline=None, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)  # fmt: skip


# -- row 7: data never names code ---------------------------------------------------------------
def _python(code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=600)  # fmt: skip


def test_a_module_env_id_is_refused_and_its_module_never_imported():
    code = """
import sys
from experiments.run import build
from experiments.paper import table1 as parameters
from experiments.bench import problems
from experiments.teach import session
cfg = {"run": {"env": "this:ButtonPress-v0"}, "env": {}, "social": {"model": "xcs"}}
for call in (lambda: build.make_env("this:ButtonPress-v0", {}),
             lambda: problems.make_env(cfg),
             lambda: getattr(session, "check_session", None)(cfg, 0)
                     if hasattr(session, "check_session") else session.check_config(cfg)):
    try:
        call()
    except ValueError as e:
        assert "this:ButtonPress-v0" in str(e) and "sgxcs/ButtonPress-v0" in str(e), e
    else:
        raise AssertionError("accepted")
assert parameters.max_steps(cfg) is None
print("imported" if "this" in sys.modules else "clean")
"""
    out = _python(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "clean"
    assert "Beautiful is better" not in out.stdout + out.stderr


def test_sgxcs_run_of_a_config_naming_a_module_is_refused_in_one_line(tmp_path):
    config = tmp_path / "c.toml"
    text = (ROOT / "experiments" / "configs" / "buttons_xcs.toml").read_text()
    config.write_text(text.replace('"sgxcs/ButtonPress-v0"', '"this:ButtonPress-v0"'))
    assert "this:ButtonPress-v0" in config.read_text()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "experiments", "run", str(config), "--out",
                          str(tmp_path / "r")], capture_output=True, text=True, env=env,
                         cwd=tmp_path, timeout=600)  # fmt: skip
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sgxcs: error: run.env='this:ButtonPress-v0'")
    assert "Beautiful is better" not in out.stdout + out.stderr
    assert not (tmp_path / "r" / "summary.json").exists()


@pytest.mark.parametrize("env_id", ["Nope-v0", "sgxcs/ButtonPress", 3, ["sgxcs/Mux6-v0"], None])
def test_an_unknown_env_id_is_refused_listing_the_known_ones(env_id):
    with pytest.raises(ValueError, match=r"run\.env=.*expected one of \[.*'sgxcs/Mux6-v0'"):
        env_spec(env_id)


def test_a_users_own_env_registers_itself_and_is_named_by_its_id():
    import gymnasium as gym

    from envs import MultiplexerEnv

    gym.register(id="mine/Bits-v0", entry_point=lambda: MultiplexerEnv(n_bits=6))
    try:
        with pytest.raises(ValueError) as refused:
            env_spec("x:y")
        assert "'mine/Bits-v0'" in str(refused.value)
        assert make_env("mine/Bits-v0", {}).unwrapped.n_bits == 6
    finally:
        del gym.registry["mine/Bits-v0"]


@pytest.mark.parametrize("name", ["os:system", "experiments.run.build:build_xcs", ["xcs"], 7])
def test_a_model_name_is_only_ever_a_registry_key(name):
    with pytest.raises(ValueError, match=r"model=.*expected one of \['dqn', 'mlp', 'qtable'"):
        build_model({"model": name}, 4, 2, 0)


@pytest.mark.parametrize("column, value", [("time", "nan"), ("waited_s", "-1"),
                                           ("colour", "-1"), ("problem", str(10**30))])
def test_a_recorded_session_line_out_of_range_is_refused_naming_file_and_line(tmp_path, column,
                                                                              value):  # fmt: skip
    from envs.recording import COLUMNS, SignalRecord, header, read_signal_log
    from envs.signals import Signal

    good = SignalRecord(0, 0, 0, 1.7e9, 1.5, (0, 1, 2), Signal("nod", 1), 3).line()
    parts = good.rstrip("\n").split(",")
    parts[COLUMNS.index(column)] = value
    f = tmp_path / "signals.csv"
    f.write_text(header() + ",".join(parts) + "\n")
    with pytest.raises(ValueError, match=rf"{f}:2: {column} "):
        read_signal_log(f)


# -- row 13: model files --------------------------------------------------------------------------
def _paths(data, prefix=()):
    """Every field of a JSON-like value, as a path of keys (the first item of each list)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list | tuple) and data:
        yield (*prefix, 0)
        yield from _paths(data[0], (*prefix, 0))


def _mutated(data, path, value):
    out = copy.deepcopy(data)
    node = out
    for k in path[:-1]:
        node = node[k]
    if isinstance(node, tuple):
        return None
    node[path[-1]] = value
    return out


def _trained_xcs(pending: bool) -> XCS:
    x = XCS(6, 2, XCSConfig(N=60), seed=0)
    rng = np.random.default_rng(0)
    for i in range(200):
        s = rng.integers(0, 2, 6).astype(np.int8)
        a = x.act(s, True)
        x.learn(s, a, 1000.0 if a == s[0] else 0.0, None if i % 3 == 2 else s, i % 3 == 2)
    s = rng.integers(0, 2, 6).astype(np.int8)
    x.learn(s, x.act(s, True), 5.0, s, False)
    if not pending:
        x.act(s, True)  # the [A] of the last act is saved instead
    return x


def _use(model, n_inputs: int, steps: int = 40) -> None:
    """Act, learn and predict on random states: a loaded model must work."""
    rng = np.random.default_rng(1)
    for i in range(steps):
        s = rng.integers(0, 2, n_inputs).astype(np.int8)
        a = model.act(s, explore=bool(i % 2))
        model.learn(s, a, 1000.0, s, i % 3 == 0)
        assert np.isfinite(model.predict(s).system).all()


XCS_FILES = {p: _trained_xcs(p).to_dict() for p in (False, True)}
XCS_FIELDS = sorted({(p, f) for p, d in XCS_FILES.items() for f in _paths(d)}, key=str)


@SETTINGS
@given(st.sampled_from(XCS_FIELDS), st.sampled_from(HOSTILE))
def test_property_an_edited_xcs_file_loads_and_works_or_is_refused_by_name(tmp_path, field, value):
    pending, path = field
    data = _mutated(XCS_FILES[pending], path, value)
    f = tmp_path / "task_model.json"
    f.write_text(json.dumps(data))
    try:
        model = XCS.from_file(f)
    except ValueError as e:
        assert str(f) in str(e)
        return
    _use(model, 6)
    model.save(tmp_path / "again.json")
    XCS.from_file(tmp_path / "again.json")


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("classifiers", 0, "uid"), 2**63, "uid"),
        (("time",), 10**30, "time"),
        (("classifiers", 0, "time_stamp"), 10**30, "time_stamp"),
        (("classifiers", 0, "experience"), 10**30, "experience"),
        (("classifiers", 0, "fitness"), 1e308, "fitness"),
        (("next_uid",), 2**63, "next_uid"),
        (("pending", "reward"), 1e308, "pending reward"),
        (("pending", "uids", 0), 2**64, "uids"),
        (("config", "theta_del"), 2**70, "theta_del"),
        (("config", "N"), 10**30, "N"),
    ],
)
def test_xcs_file_fields_out_of_range_are_refused_naming_file_and_field(tmp_path, path, value,
                                                                        field):  # fmt: skip
    f = tmp_path / "task_model.json"
    f.write_text(json.dumps(_mutated(XCS_FILES[True], path, value)))
    with pytest.raises(ValueError) as e:
        XCS.from_file(f)
    assert str(f) in str(e.value) and field in str(e.value)


@pytest.mark.parametrize("text", ["[" * 100_000, '{"a":' * 50_000, "1" * 5000])
def test_deeply_nested_or_huge_json_is_refused_naming_the_file(tmp_path, text):
    f = tmp_path / "m.json"
    f.write_text(text)
    for load in (XCS.from_file, lambda p: QTable(4, 3).load(p)):
        with pytest.raises(ValueError, match="not a readable"):
            load(f)


def _trained_qtable() -> QTable:
    q = QTable(4, 3, seed=0)
    rng = np.random.default_rng(0)
    for i in range(60):
        s = rng.integers(0, 2, 4)
        q.learn(s, q.act(s, True), 10.0, s, i % 2 == 0)
    return q


Q_FILE = _trained_qtable().to_dict()


@SETTINGS
@given(st.sampled_from(sorted(_paths(Q_FILE), key=str)), st.sampled_from(HOSTILE))
def test_property_an_edited_qtable_file_loads_and_works_or_is_refused_by_name(tmp_path, path,
                                                                              value):  # fmt: skip
    f = tmp_path / "task_model.json"
    f.write_text(json.dumps(_mutated(Q_FILE, path, value)))
    model = QTable(4, 3)
    try:
        model.load(f)
    except ValueError as e:
        assert str(f) in str(e)
        return
    _use(model, 4)


# -- row 13: neural files -------------------------------------------------------------------------
torch = pytest.importorskip("torch")
torch.set_num_threads(1)


def _tensor_values(t):
    """Hostile replacements of a saved tensor: NaN / inf / huge in one place, other shapes."""
    out = [t.reshape(-1)[:0], torch.zeros(3, 3)]
    if t.numel():
        for v in (float("nan"), float("inf"), 1e30) if t.dtype.is_floating_point else (-1, 255):
            u = t.clone()
            u.view(-1)[0] = v
            out.append(u)
    return out


def _neural(kind: str):
    from neural.contingency import LearnedContingency, LearnedContingencyParams
    from neural.dqn import DQN, DQNParams
    from neural.social import SocialMLP, SocialMLPParams

    rng = np.random.default_rng(0)
    if kind == "cont":
        p = LearnedContingencyParams(hidden=(8,), batch_size=4, buffer_size=50, vocabulary=4)
        c = LearnedContingency(4, p, seed=0)
        for i in range(20):
            c.observe(rng.integers(0, 2, 4), [np.array([1, 0], dtype=np.int8), ("nod", 1)][i % 2])
        return c, lambda: LearnedContingency(4, p, seed=1)
    if kind == "dqn":
        p = DQNParams(hidden=(8,), learning_starts=4, batch_size=4, buffer_size=50,
                      train_every=2, target_every=3, bootstrap_buffer_size=20,
                      bootstrap_batch_size=4)  # fmt: skip
        make = lambda: DQN(4, 3, p, seed=1)  # noqa: E731
    else:
        p = SocialMLPParams(hidden=(8,), batch_size=4, buffer_size=50)
        make = lambda: SocialMLP(4, 3, p, seed=1)  # noqa: E731
    m = make()
    for i in range(40):
        s = rng.integers(0, 2, 4)
        a = m.act(s, True)
        m.learn(s, a, 1000.0, s, i % 3 == 2)
        m.learn_target(s, a, 500.0)
    return m, make


def _use_neural(kind: str, model) -> None:
    rng = np.random.default_rng(1)
    if kind == "cont":
        for i in range(20):
            s = rng.integers(0, 2, 4)
            model.observe(s, ("nod", i % 3))
            model.social_state(s)
        return
    for i in range(20):
        s = rng.integers(0, 2, 4)
        a = model.act(s, explore=bool(i % 2))
        model.learn(s, a, 1000.0, s, i % 3 == 0)
        model.learn_target(s, a, 500.0)
        assert np.isfinite(model.predict(s).system).all()


@pytest.fixture(scope="module")
def neural_files(tmp_path_factory):
    out = {}
    for kind in ("dqn", "mlp", "cont"):
        model, make = _neural(kind)
        f = tmp_path_factory.mktemp(kind) / "model.pt"
        model.save(f)
        out[kind] = (torch.load(f, weights_only=True), make)
    return out


NEURAL_CASES = st.sampled_from(["dqn", "mlp", "cont"]).flatmap(
    lambda kind: st.tuples(st.just(kind), st.integers(0, 10**6), st.integers(0, 10**6))
)


@settings(max_examples=80, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(NEURAL_CASES)
def test_property_an_edited_neural_file_loads_and_works_or_is_refused_by_name(
    tmp_path, neural_files, case
):  # fmt: skip
    kind, i, j = case
    data, make = neural_files[kind]
    fields = sorted(_paths(data), key=str)
    path = fields[i % len(fields)]
    node = data
    for k in path:
        node = node[k]
    values = (_tensor_values(node) if isinstance(node, torch.Tensor) else []) + HOSTILE
    edited = _mutated(data, path, values[j % len(values)])
    if edited is None:
        return
    f = tmp_path / "model.pt"
    torch.save(edited, f)
    model = make()
    try:
        model.load(f)
    except ValueError as e:
        assert str(f) in str(e)
        return
    _use_neural(kind, model)


@pytest.mark.parametrize("kind", ["dqn", "mlp"])
def test_nan_weights_and_a_malformed_rng_are_refused_at_load(tmp_path, neural_files, kind):
    data, make = neural_files[kind]
    f = tmp_path / "model.pt"
    weights = next(k for k in data["net"] if k.endswith("weight"))
    bad = copy.deepcopy(data)
    bad["net"][weights] = torch.full_like(data["net"][weights], float("nan"))
    torch.save(bad, f)
    with pytest.raises(ValueError, match=rf"{f}: net\.{weights}: a weight is not finite"):
        make().load(f)
    for rng in ({"bit_generator": "PCG64"}, {**data["rng"], "state": {"state": -1, "inc": 1}}):
        bad = copy.deepcopy(data)
        bad["rng"] = rng
        torch.save(bad, f)
        with pytest.raises(ValueError, match=rf"{f}: rng .*expected a numpy PCG64"):
            make().load(f)


# -- rows 12 and 13: bench ---------------------------------------------------------------------
def _bench(tmp_path, *extra):
    return main(["bench", "--learning", "--only", "mux6", "--seeds", "1", "--problems", "20",
                 "--window", "5", "--quiet", "--no-xcsf", *extra])  # fmt: skip


@pytest.fixture
def no_work(monkeypatch):
    """Any learning loop run fails the test: what is refused must be refused before the work."""
    from experiments import bench

    def fail(*args, **kwargs):
        raise AssertionError("the work ran before the refusal")

    monkeypatch.setattr(bench, "sgxcs_mux", fail)
    monkeypatch.setattr(bench, "sgxcs_maze", fail)


@pytest.mark.parametrize("option", ["--json", "--markdown"])
def test_bench_learning_refuses_a_folder_as_output_before_any_work(tmp_path, capsys, no_work,
                                                                   option):  # fmt: skip
    (tmp_path / "d").mkdir()
    other = "--markdown" if option == "--json" else "--json"
    code = main(["bench", "--learning", "--only", "mux6", "--seeds", "1", "--problems", "20",
                 "--quiet", "--no-xcsf", option, str(tmp_path / "d"), other,
                 str(tmp_path / "x.out")])  # fmt: skip
    assert code == 2
    assert f"{option} {tmp_path / 'd'}: is a folder" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_bench_refuses_an_output_under_a_file_before_any_work(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    code = main(["bench", "--only", "mux6", "--problems", "10", "--no-run", "--no-xcsf",
                 "--quiet", "--json", str(tmp_path / "f" / "b.json")])  # fmt: skip
    assert code == 2
    assert "is a file; expected a folder there" in capsys.readouterr().err


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda r: r.update(accuracy_last="x"), "accuracy_last='x'"),
        (lambda r: r.pop("macro"), "no field 'macro'"),
        (lambda r: r.update(seed=2**63), "seed="),
        (lambda r: r.update(problem="mux999"), "problem='mux999'"),
        (lambda r: r.update(macro_over_N=float("nan")), "macro_over_N=nan"),
    ],
)
def test_bench_learning_refuses_a_damaged_stored_row_naming_file_row_and_field(
    tmp_path, capsys, monkeypatch, edit, field
):  # fmt: skip
    store = tmp_path / "l.json"
    assert _bench(tmp_path, "--json", str(store)) == 0
    data = json.loads(store.read_text())
    edit(data["rows"][0])
    store.write_text(json.dumps(data))
    capsys.readouterr()
    before = store.read_text()
    from experiments import bench

    monkeypatch.setattr(bench, "sgxcs_mux", lambda *a: (_ for _ in ()).throw(AssertionError))
    assert _bench(tmp_path, "--json", str(store)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{store}: rows[0]: {field}" in err[0] and "--fresh" in err[0]
    assert store.read_text() == before


def test_bench_learning_refuses_an_unreadable_store(tmp_path, capsys, no_work):
    store = tmp_path / "l.json"
    store.write_text("[" * 100_000)
    assert _bench(tmp_path, "--json", str(store)) == 2
    assert f"{store}: not a readable" in capsys.readouterr().err
