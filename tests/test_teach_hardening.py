"""Issue 20's rows of the teaching page and its session folder: one server per folder, a resume
that writes nothing until its replay has matched, a bounded log of refusals, checked query
parameters, a JSON depth limit, every session option checked before the folder or the server
exists, and a recording cut short refused by its counts."""

from __future__ import annotations

import hashlib
import http.client
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from teach_helpers import Client, open_session, short_config, teach, wait_for, waiting

pytest.importorskip("aiohttp")

from envs.recording import header  # noqa: E402
from experiments.cli import main  # noqa: E402
from experiments.run import folder as runfolder  # noqa: E402
from experiments.teach import server as server_module  # noqa: E402
from experiments.teach.folder import SessionFolder  # noqa: E402
from experiments.teach.server import HEADERS, RefusalLog, Server, json_depth  # noqa: E402
from experiments.teach.session import Session  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _hashes(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (dot files too) -> its SHA-256."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _one_error_line(err: str, *texts: str) -> str:
    """The single stderr line of a refused command, checked to hold ``texts``."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sgxcs: error: ") and "Traceback" not in err, err
    for text in texts:
        assert text in lines[0], (text, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A finished session of 24 problems taught rightly (with a teach.log of its own)."""
    out = tmp_path_factory.mktemp("teach") / "session"
    session = open_session(out)
    session.start()
    teach(session)
    assert session.join(120) and session.status == "ended", session.reason
    (out / "teach.log").write_text("an earlier session's log\n")
    return out


@pytest.fixture
def copy(recorded, tmp_path):
    """A copy of the recorded session to damage."""
    out = tmp_path / "session"
    shutil.copytree(recorded, out)
    return out


def _teach(out: Path, *extra: str) -> list[str]:
    return ["teach", "--out", str(out), "--no-browser", *extra]


# -- row 1: one server per session folder ---------------------------------------------------------


def _start(out: Path, stderr) -> tuple[subprocess.Popen, Client]:
    """``sgxcs teach --out OUT`` in a subprocess (a 600 s step: it writes nothing meanwhile)."""
    cmd = [sys.executable, "-m", "experiments", "teach", "--out", str(out), "--no-browser",
           "--set", "run.problems=30", "--delay", "600"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=stderr,
                            text=True)  # fmt: skip
    line = proc.stdout.readline()
    m = re.search(r"http://\S+", line)
    assert m, f"no address in {line!r}"
    return proc, Client(m.group(0))


def test_a_second_server_on_a_session_folder_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "s"
    with open(tmp_path / "stderr", "w") as err:
        proc, client = _start(out, err)
    try:
        wait_for(lambda: client.state()["wait"], timeout=60, what="the first step")
        before = _hashes(out)
        assert main(_teach(out)) == 2
        _one_error_line(capsys.readouterr().err, str(out), "another sgxcs teach is serving")
        with pytest.raises(ValueError, match="another sgxcs teach is serving"):
            SessionFolder.open(out, None, None, short_config())
        assert _hashes(out) == before
        assert client.state()["status"] == "waiting"  # the first server goes on
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    assert proc.returncode == 0
    SessionFolder.open(out, None, None, short_config()).close()  # free again once it ended


def test_two_openings_in_one_process_are_refused_too(tmp_path):
    config = short_config()
    first = SessionFolder.open(tmp_path / "s", config, 0, config)
    try:
        with pytest.raises(ValueError, match=f"{tmp_path / 's'}: another sgxcs teach"):
            SessionFolder.open(tmp_path / "s", config, 0, config)
    finally:
        first.close()
    SessionFolder.open(tmp_path / "s", config, 0, config).close()
    kind, _ = runfolder.kind_of(tmp_path / "s")
    assert kind == "teaching session" and (tmp_path / "s" / runfolder.MARK).exists()


@pytest.mark.parametrize(
    "files, kind",
    [
        ({"summary.json": "{}\n"}, "run"),
        ({"trials.csv": "problem\n"}, "run"),
        ({"sweep.json": "{}\n"}, "study"),
        ({"reproduction.json": "{}\n"}, "reproduction"),
        ({runfolder.MARK: '{"kind": "run", "part_of": null}\n'}, "run"),
        ({runfolder.MARK: '{"kind": "study", "part_of": null}\n', runfolder.LOCK: ""}, "study"),
    ],
)
def test_a_folder_of_another_kind_is_refused_by_claim(tmp_path, capsys, files, kind):
    out = tmp_path / "other"
    out.mkdir()
    for name, text in files.items():
        (out / name).write_text(text)
    before = _hashes(out)
    assert main(_teach(out)) == 2
    _one_error_line(capsys.readouterr().err, str(out), f"holds a {kind}", "not a teaching session")
    assert _hashes(out) == before  # not even a lock file left behind


# -- row 2: a resume writes nothing until its replay has matched ----------------------------------


def _edit_state(out: Path, call: int) -> None:
    """Change the gaze of recorded call ``call`` in signals.csv (still a valid line)."""
    path = out / "signals.csv"
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[call + 1].split(",")
    fields[7] = str((int(fields[7]) + 1) % 5)  # gaze
    lines[call + 1] = ",".join(fields)
    path.write_text("".join(lines))


def test_a_diverging_replay_leaves_the_session_folder_byte_for_byte(copy, capsys):
    _edit_state(copy, 10)
    before = _hashes(copy)
    assert main(_teach(copy)) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("sgxcs: error: ") and "call 10 of the recorded session" in last, err
    assert "the session folder is as it was" in last and "Traceback" not in err
    assert _hashes(copy) == before


def test_a_diverging_trial_leaves_the_session_folder_byte_for_byte(copy, capsys):
    path = copy / "trials.csv"
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[6].split(",")  # problem 5: one step more than it took
    fields[2] = str(int(fields[2]) + 1)
    lines[6] = ",".join(fields)
    path.write_text("".join(lines))
    before = _hashes(copy)
    assert main(_teach(copy)) == 2
    assert "problem 5 replays to" in capsys.readouterr().err
    assert _hashes(copy) == before


def test_an_interrupt_mid_replay_leaves_the_session_folder_byte_for_byte(copy, monkeypatch):
    """SIGTERM lands at the sixth replayed problem (and the replay waits until the command has
    taken it): the session ends without saving its partial replay."""
    record = Session._record_trial
    landed = []

    def record_and_interrupt(self, trial):
        record(self, trial)
        if trial.problem == 5 and not landed:
            landed.append(trial.problem)
            os.kill(os.getpid(), signal.SIGTERM)
            wait_for(lambda: self.exchange.ended, timeout=60, what="the interrupt")

    monkeypatch.setattr(Session, "_record_trial", record_and_interrupt)
    before = _hashes(copy)
    assert main(_teach(copy)) == 0
    assert landed == [5]
    assert _hashes(copy) == before
    monkeypatch.undo()
    session = Session(SessionFolder.open(copy, None, None, short_config()))
    session.start()  # and the untouched session still replays to its end
    assert session.join(60) and session.status == "ended", session.reason
    assert session.summary()["progress"]["problems"] == 24


def test_a_replay_that_runs_out_of_signals_writes_nothing(copy):
    """The guard behind the counts check: the first live call before every recorded problem
    has been replayed is refused (the recording is cut short)."""
    before = _hashes(copy)
    folder = SessionFolder.open(copy, None, None, short_config())
    folder.records = folder.records[:5]  # as if the file held only five of its calls
    session = Session(folder)
    session.start()
    assert session.join(60) and session.status == "error"
    assert "the recording ends at call 5" in session.reason and session.replay_failed
    assert _hashes(copy) == before


# -- row 15 (part): a recording cut to its header --------------------------------------------------


@pytest.mark.parametrize(
    "name, text",
    [("signals.csv", "0 signals given in 0 calls"), ("trials.csv", "0 problems recorded")],
)
def test_a_recording_cut_to_its_header_is_refused_naming_the_file_and_counts(
    copy, capsys, name, text
):
    path = copy / name
    path.write_text(path.read_text().splitlines(keepends=True)[0])
    before = _hashes(copy)
    assert main(_teach(copy)) == 2
    line = _one_error_line(capsys.readouterr().err, str(path), text, "cut short")
    assert re.search(r"progress says \d+", line)
    assert _hashes(copy) == before


# -- row 11: every option checked before the folder or the server exists --------------------------


@pytest.mark.parametrize(
    "options, text",
    [
        (["--seed", "-1"], "--seed -1: expected an integer >= 0"),
        (["--set", "task.N=abc"], "N='abc'"),
        (["--set", "env.n_buttons=100000"], "N=2000 is invalid"),
        (["--set", "agent.bootstrap_actions=bogus"], "bootstrap_actions='bogus'"),
        (["--set", "run.env=this:ButtonPress-v0"], "this:ButtonPress-v0"),
        (["--delay", "nan"], "delay=nan"),
        (["--delay", "inf"], "delay=inf"),
        (["--port", "70000"], "--port 70000"),
    ],
)
def test_a_bad_option_is_refused_before_any_folder_exists(tmp_path, capsys, options, text):
    out = tmp_path / "new" / "session"
    assert main(_teach(out, *options)) == 2
    _one_error_line(capsys.readouterr().err, text)
    assert not (tmp_path / "new").exists()


def test_the_corrected_command_then_works(tmp_path, capsys):
    out = tmp_path / "new" / "session"
    assert main(_teach(out, "--set", "task.N=abc")) == 2
    assert not (tmp_path / "new").exists()
    capsys.readouterr()
    assert main(_teach(out, "--set", "run.problems=1", "--delay", "0.2")) == 0
    meta = json.loads((out / "session.json").read_text())
    assert meta["progress"]["problems"] == 1
    assert "session ended" in (out / "teach.log").read_text()


def test_a_port_in_use_leaves_no_folder(tmp_path, capsys):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        out = tmp_path / "new" / "session"
        assert main(_teach(out, "--port", str(port))) == 2
    _one_error_line(capsys.readouterr().err, f"cannot listen on 127.0.0.1:{port}")
    assert not (tmp_path / "new").exists()


def _set(meta: dict, path: tuple, value) -> None:
    d = meta
    for key in path[:-1]:
        d = d.setdefault(key, {})
    d[path[-1]] = value


@pytest.mark.parametrize(
    "path, value, text",
    [
        (("config", "task", "N"), "big", "N='big'"),
        (("seed",), -1, "seed -1: expected an integer >= 0"),
        (("seed",), "0", "seed '0'"),
        (("config", "env", "n_buttons"), 100000, "N=2000 is invalid"),
        (("config", "agent", "bootstrap_actions"), "bogus", "bootstrap_actions='bogus'"),
        (("config", "run", "env"), "this:ButtonPress-v0", "this:ButtonPress-v0"),
        (("config", "run", "problems"), "many", "run.problems='many'"),
        (("config",), {}, "config {}"),
        (("config",), "x", "config 'x'"),
        (("progress",), "x", "progress 'x'"),
        (("progress",), {"problems": -1, "signals_given": 0}, "progress {"),
        (("format",), "other", "not a session of sgxcs teach"),
    ],
)
def test_a_bad_value_in_session_json_is_refused_leaving_the_folder_as_it_was(
    tmp_path, capsys, path, value, text
):
    config = short_config()
    out = tmp_path / "s"
    SessionFolder.open(out, config, 0, config).close()
    meta = json.loads((out / "session.json").read_text())
    _set(meta, path, value)
    (out / "session.json").write_text(json.dumps(meta))
    before = _hashes(out)
    assert main(_teach(out)) == 2
    _one_error_line(capsys.readouterr().err, str(out / "session.json"), text)
    assert _hashes(out) == before


# -- rows 8, 9, 10: the page ----------------------------------------------------------------------


def _raw(client: Client, method: str, path: str, body: bytes | None = None,
         headers: dict | None = None) -> tuple[int, dict, dict]:  # fmt: skip
    """(status, JSON body, headers) of one request."""
    conn = http.client.HTTPConnection(client.host, client.port, timeout=30)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        data = r.read()
        return r.status, json.loads(data), dict(r.getheaders())
    finally:
        conn.close()


@pytest.fixture
def served(tmp_path):
    session = open_session(tmp_path / "s", delay=60)
    server = Server(session)
    session.start()
    client = Client(server.start())
    wait_for(lambda: waiting(session), what="the first step")
    yield session, client, server
    session.end()
    session.join(120)
    server.stop()


def _page_error(status: int, body: dict, headers: dict, want: int, text: str) -> None:
    assert status == want and text in body["error"], (status, body)
    for name, value in HEADERS.items():
        assert headers.get(name) == value, name


@pytest.mark.parametrize(
    "query, text",
    [
        ("since=999999999&wait=nan", "wait='nan'"),
        ("wait=inf", "wait='inf'"),
        ("wait=-1", "wait='-1'"),
        ("wait=25.5", "expected seconds, a finite number in 0..25"),
        ("wait=1e3", "wait='1e3'"),
        ("wait=", "wait=''"),
        ("since=abc", "since='abc'"),
        ("since=1.5", "since='1.5'"),
        ("since=" + "9" * 30, "expected a version"),
        ("since=-2", "since='-2'"),
        ("since=1&since=2", "'since' given more than once"),
        ("x=1", "unknown query parameter 'x'"),
    ],
)
def test_a_bad_query_parameter_gets_the_pages_400(served, query, text):
    _, client, _ = served
    status, body, headers = _raw(client, "GET", f"{client.base}api/state?{query}")
    _page_error(status, body, headers, 400, text)


def test_good_query_parameters_and_none_elsewhere(served):
    _, client, _ = served
    for query in ("", "since=-1&wait=0", "wait=0.05", "since=0&wait=2.5"):
        status, body, _ = _raw(client, "GET", f"{client.base}api/state?{query}")
        assert status == 200 and "version" in body, query
    status, body, headers = _raw(client, "GET", f"{client.base}teach.js?v=1")
    _page_error(status, body, headers, 400, "this address takes none")


@pytest.mark.parametrize(
    "body, text",
    [
        (b"[" * 2000 + b"]" * 2000, "nests deeper than 4 levels"),
        (b'{"type": "end", "x": [[[[1]]]]}', "nests deeper than 4 levels"),
        (b'{"type": "settings", "delay": NaN}', "NaN is not a JSON number"),
        (b'{"type": "settings", "delay": Infinity}', "Infinity is not a JSON number"),
    ],
)
def test_a_deep_or_non_finite_body_gets_the_pages_400(served, body, text):
    session, client, _ = served
    before = client.state()["settings"]
    status, answer, headers = _raw(client, "POST", f"{client.base}api/message", body,
                                   {"Content-Type": "application/json"})  # fmt: skip
    _page_error(status, answer, headers, 400, text)
    assert client.state()["settings"] == before and not session.ended


def test_a_bracket_inside_a_string_is_not_nesting():
    assert json_depth(b'{"a": "[[[[[[\\"{{{{"}', 4) == 1
    assert json_depth(b"[[[]]]", 4) == 3
    assert json_depth(b"[" * 100, 4) == 5  # counted only until past the limit


def test_a_failure_inside_a_handler_is_the_pages_500(served, monkeypatch):
    session, client, _ = served

    def broken(msg):
        raise RuntimeError("a bug")

    monkeypatch.setattr(session, "message", broken)
    status, body, headers = _raw(client, "POST", f"{client.base}api/message", b'{"type": "end"}',
                                 {"Content-Type": "application/json"})  # fmt: skip
    _page_error(status, body, headers, 500, "the server failed on this request (RuntimeError)")


def test_the_refusal_log_logs_a_few_then_counts(caplog):
    now = [0.0]
    refusals = RefusalLog(burst=3, interval=60.0, clock=lambda: now[0])
    with caplog.at_level("WARNING", logger="sgxcs.teach"):
        for _ in range(1000):
            refusals.refused("x" * 10_000)  # a long header value is cut
        now[0] = 61.0
        refusals.refused("later")
        refusals.flush()
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 5
    assert all(len(line) <= 420 for line in lines)
    assert lines[3] == "refused 997 more requests in the last 61 s (not logged one by one)"
    assert lines[4] == "refused later"


def test_3000_refused_requests_add_a_bounded_number_of_bytes_to_the_logs(tmp_path):
    out = tmp_path / "s"
    with open(tmp_path / "stderr", "w") as err:
        proc, client = _start(out, err)
    try:
        wait_for(lambda: client.state()["wait"], timeout=60, what="the first step")
        log_before = (out / "teach.log").stat().st_size
        err_before = (tmp_path / "stderr").stat().st_size
        start = time.monotonic()
        conn = http.client.HTTPConnection(client.host, client.port, timeout=30)
        for i in range(3000):  # one connection, kept alive: a flood from a local process
            conn.request("GET", f"/wrongtoken{i}/api/state", headers={"Host": "x" * 2000})
            r = conn.getresponse()
            r.read()
            assert r.status == 403
        conn.close()
        grown = [(out / "teach.log").stat().st_size - log_before,
                 (tmp_path / "stderr").stat().st_size - err_before]  # fmt: skip
        intervals = 1 + int((time.monotonic() - start) // server_module.REFUSAL_INTERVAL_S)
        bound = (server_module.LOGGED_REFUSALS + 1) * 600 * intervals  # ~60 KB unbounded here
        assert all(0 < g <= bound for g in grown), grown
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    text = (out / "teach.log").read_text()
    logged = len(re.findall(r"WARNING refused (?!\d+ more)", text))
    counted = sum(int(n) for n in re.findall(r"refused (\d+) more requests", text))
    assert logged >= server_module.LOGGED_REFUSALS and logged + counted == 3000


def test_a_new_folder_begins_with_the_header_only_files_a_killed_start_may_leave(tmp_path):
    """A folder holding only what a session that never began leaves is a new session."""
    out = tmp_path / "s"
    out.mkdir()
    (out / "signals.csv").write_text(header())
    (out / runfolder.MARK).write_text('{"kind": "teaching session", "part_of": null}\n')
    config = short_config()
    SessionFolder.open(out, config, 0, config).close()
    assert json.loads((out / "session.json").read_text())["progress"] is None
