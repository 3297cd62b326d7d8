"""The teaching page's server refuses what it must (a wrong token, a foreign Host or Origin,
bad or too many messages, a non-loopback address), and a killed server's session resumes from
its folder."""

from __future__ import annotations

import http.client
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from teach_helpers import Client, open_session, right_signal, wait_for, waiting

pytest.importorskip("aiohttp")

from experiments.cli import main  # noqa: E402
from experiments.teach.server import MESSAGE_BURST, Server  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def served(tmp_path):
    session = open_session(tmp_path / "s", delay=60)
    server = Server(session)
    session.start()
    client = Client(server.start())
    wait_for(lambda: waiting(session), what="the first step")
    yield session, client
    session.end()
    session.join(120)
    server.stop()


def _unchanged(client: Client, before: dict) -> None:
    after = client.state()
    for snap in (before, after):
        snap.pop("version"), snap["wait"].pop("left_s")
    assert after == before


def test_the_page_is_served_with_the_token_and_strict_headers(served):
    _, client = served
    conn = http.client.HTTPConnection(client.host, client.port, timeout=60)
    conn.request("GET", client.base)
    r = conn.getresponse()
    page = r.read().decode()
    assert r.status == 200 and "teach.js" in page
    assert "default-src 'none'" in r.getheader("Content-Security-Policy")
    assert r.getheader("X-Frame-Options") == "DENY"
    assert not re.search(r"(src|href)=\"(https?:)?//", page)  # nothing loaded from elsewhere
    for name in ("teach.js", "teach.css", "icon.svg"):
        assert client.request("GET", client.base + name)[0] == 200


@pytest.mark.parametrize(
    "path",
    ["/", "/api/state", "/wrongtoken/api/state", "/wrongtoken/", "/favicon.ico"],
)
def test_a_request_without_the_token_is_refused(served, path):
    _, client = served
    status, body = client.request("GET", path)
    assert status == 403 and "token" in body["error"]
    before = client.state()
    post = path.replace("api/state", "api/message")
    json_type = {"Content-Type": "application/json"}
    status, body = client.request("POST", post, b'{"type": "end"}', json_type)
    assert status == 403
    _unchanged(client, before)


@pytest.mark.parametrize(
    "headers, text",
    [
        ({"Host": "evil.example"}, "Host 'evil.example' is not this server's"),
        ({"Host": "127.0.0.1:1"}, "is not this server's"),
        ({"Origin": "http://evil.example"}, "Origin 'http://evil.example' is not this page's"),
        ({"Origin": "null"}, "Origin 'null'"),
        ({"Sec-Fetch-Site": "cross-site"}, "a cross-site request"),
    ],
)
def test_a_foreign_host_or_origin_is_refused(served, headers, text):
    _, client = served
    before = client.state()
    status, body = client.send({"type": "end"}, headers)
    assert status == 403 and text in body["error"]
    status, _ = client.request("GET", client.base + "api/state", headers=headers)
    assert status == 403
    _unchanged(client, before)


def test_the_pages_own_origin_is_accepted(served):
    session, client = served
    status, body = client.send({"type": "pause"}, {"Origin": f"http://127.0.0.1:{client.port}"})
    assert status == 200, body
    assert client.state()["status"] == "paused"


@pytest.mark.parametrize(
    "body, headers, status, text",
    [
        (b"{nod", {}, 400, "the message is not JSON"),
        (b"\xff\xfe", {}, 400, "the message is not JSON"),
        (b'"nod"', {}, 400, "a message must be a JSON object"),
        (b'{"type": "signal", "signal": "wave", "call": 0}', {}, 400, "unknown signal 'wave'"),
        (b'{"type": "point", "button": 9, "call": 0}', {}, 400, "button 9 is out of range"),
        (b'{"type": "point", "button": 0, "call": 0}', {}, 400, "expected 1..5"),
        (b'{"type": "end"}', {"Content-Type": "text/plain"}, 415, "expected application/json"),
        (b'{"type": "end", "x": "' + b"a" * 5000 + b'"}', {}, 413, "at most 4096 bytes"),
    ],
)
def test_a_bad_message_gets_a_clear_error_and_changes_nothing(served, body, headers, status, text):
    _, client = served
    before = client.state()
    got, answer = client.send(body, headers)
    assert got == status and text in answer["error"]
    _unchanged(client, before)


def test_a_flood_of_messages_is_refused_beyond_the_limit(served):
    session, client = served
    before = client.state()
    codes = []
    for i in range(MESSAGE_BURST + 30):  # a few hundred milliseconds of messages
        delay = 10 + i
        codes.append((delay, client.send({"type": "settings", "delay": delay})[0]))
    accepted = [d for d, c in codes if c == 200]
    refused = [c for _, c in codes if c != 200]
    assert refused and set(refused) == {429}
    assert client.state()["settings"]["delay"] == accepted[-1]  # refused ones changed nothing
    assert client.state()["signals"] == before["signals"]


def test_a_non_loopback_host_needs_allow_remote(tmp_path, capsys):
    session = open_session(tmp_path / "s")
    with pytest.raises(ValueError, match="not a loopback address; add --allow-remote"):
        Server(session, host="0.0.0.0")
    code = main(["teach", "--out", str(tmp_path / "c"), "--host", "0.0.0.0", "--no-browser"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--allow-remote" in err and "Traceback" not in err


# -- a killed server ------------------------------------------------------------------------------


def _start(out: Path) -> tuple[subprocess.Popen, Client]:
    cmd = [sys.executable, "-m", "experiments", "teach", "--out", str(out), "--no-browser",
           "--set", "run.problems=30", "--delay", "60"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://\S+", line)
    assert m, f"no address in {line!r}"
    return proc, Client(m.group(0))


def _until(client: Client, predicate, timeout: float = 120.0) -> dict:
    """The first state (long-polled) for which ``predicate`` holds."""
    version, end = -1, time.monotonic() + timeout
    while time.monotonic() < end:
        snap = client.state(version, wait=5)
        if predicate(snap):
            return snap
        version = snap["version"]
    raise AssertionError("the state never came")


def _teach_over_http(client: Client, problems: int) -> dict:
    """Teach rightly over HTTP until ``problems`` problems are done; the last state."""
    version = -1
    while True:
        time.sleep(0.02)  # a page polls at most a few dozen times a second
        snap = client.state(version, wait=5)
        version = snap["version"]
        if (snap["progress"] or {}).get("problems", 0) >= problems or snap["status"] == "ended":
            return snap
        w = snap["wait"]
        if w is None or w["head"] is not None or snap["board"]["step"] != w["step"]:
            continue
        head, button = right_signal(snap)
        if w["pointing"] != button - 1:
            assert client.send({"type": "point", "button": button, "call": w["call"]})[0] == 200
            time.sleep(0.06)  # under the server's flood limit (20 messages a second)
        assert client.send({"type": "signal", "signal": head, "call": w["call"]})[0] == 200
        time.sleep(0.06)


def test_a_killed_server_resumes_the_session_from_its_folder(tmp_path):
    out = tmp_path / "s"
    proc, client = _start(out)
    try:
        _teach_over_http(client, 9)
        time.sleep(0.2)
        before = client.state()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(120)
    done = before["progress"]["problems"]
    asked = before["signals"]["asked"]
    proc, client = _start(out)
    try:
        resumed = _until(client, lambda s: s["status"] == "waiting" and s["wait"])
        assert resumed["progress"]["problems"] == done
        assert resumed["signals"]["asked"] == asked  # every recorded signal is replayed
        assert resumed["board"]["buttons"] == before["board"]["buttons"]
        _teach_over_http(client, 30)
        printed = proc.stdout.read()  # the session's outcome for a person, then its folder
        assert proc.wait(120) == 0
        assert "Session ended" in printed and f"replay: sgxcs run {out / 'replay.toml'}" in printed
        assert printed.rstrip().endswith(f"results: {out}")
    finally:
        if proc.poll() is None:
            proc.kill()
    code = main(["run", str(out / "replay.toml"), "--out", str(tmp_path / "r"), "--quiet"])
    assert code == 0
    assert (tmp_path / "r" / "trials.csv").read_bytes() == (out / "trials.csv").read_bytes()
