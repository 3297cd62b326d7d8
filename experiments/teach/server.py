"""The local web server of ``sgxcs teach`` (aiohttp): the page, its state and its messages.

aiohttp because one well-kept package gives the HTTP server, the asyncio long-poll and a
clean start/stop inside a thread, with no ASGI layer or second server package to pin.

Safe by default:

- it listens on the loopback address unless told otherwise (``allow_remote``);
- every address carries a random token (``/TOKEN/...``); a request without it is refused;
- a request whose ``Host`` is not this server's, whose ``Origin`` is not the page's own, or that
  a browser marks as cross-site (``Sec-Fetch-Site``) is refused;
- a message must be a small JSON object (``Content-Type: application/json``, at most
  :data:`MAX_BODY` bytes, nested at most :data:`MAX_DEPTH` deep), at most :data:`MESSAGES_PER_S`
  a second; every query parameter is checked (known, given once, a finite number in range);
  anything else is refused with a clear error and changes nothing;
- every answer, a refusal or a failure too, is the page's own JSON with its security headers;
- the log of refusals is bounded (:class:`RefusalLog`): the first few of every minute, then one
  line counting the rest, so a flood from any local process cannot fill the disk.

Routes (under ``/TOKEN/``): ``GET`` the page (``""``, ``teach.js``, ``teach.css``),
``GET api/state?since=V`` (waits up to ``wait`` seconds for a version after V),
``POST api/message``.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import logging
import re
import secrets
import threading
import time
from importlib import resources
from typing import Any

from aiohttp import web

from experiments.teach.session import MessageError, Session

log = logging.getLogger("sgxcs.teach")

MAX_BODY = 4096
MAX_DEPTH = 4  # a message is one flat object
MESSAGES_PER_S, MESSAGE_BURST = 20.0, 40
REQUESTS_PER_S, REQUEST_BURST = 100.0, 200
MAX_WAIT_S = 25.0
MAX_VERSION = 2**63 - 1
LOGGED_REFUSALS, REFUSAL_INTERVAL_S = 10, 60.0  # refusals logged one by one per interval
SHOWN = 120  # characters of a request's own text (a header, a value) a refusal repeats
STATIC = {
    "": ("index.html", "text/html"),
    "teach.js": ("teach.js", "text/javascript"),
    "teach.css": ("teach.css", "text/css"),
    "icon.svg": ("icon.svg", "image/svg+xml"),
}
HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; "
    "img-src 'self'; connect-src 'self'; base-uri 'none'; form-action 'none'; "
    "frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class Bucket:
    """A token bucket: ``rate`` requests a second, ``burst`` at once."""

    def __init__(self, rate: float, burst: int) -> None:
        self.rate, self.burst = rate, float(burst)
        self.level = float(burst)
        self.at = time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.level = min(self.burst, self.level + (now - self.at) * self.rate)
        self.at = now
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True


class Refused(Exception):
    def __init__(self, status: int, text: str) -> None:
        super().__init__(text)
        self.status = status


class RefusalLog:
    """The log of refused requests, bounded: the first ``burst`` refusals of every
    ``interval`` seconds one line each, then one line counting the rest (written at the next
    refusal after the interval, or by :meth:`flush`)."""

    def __init__(self, burst: int = LOGGED_REFUSALS, interval: float = REFUSAL_INTERVAL_S,
                 clock=time.monotonic) -> None:  # fmt: skip
        self.burst, self.interval, self.clock = burst, interval, clock
        self.since = clock()
        self.logged = self.unlogged = 0

    def refused(self, text: str) -> None:
        """Log one refusal (``text``, cut to a line of bounded length), or count it."""
        now = self.clock()
        if now - self.since >= self.interval:
            self.flush(now)
        if self.logged < self.burst:
            self.logged += 1
            log.warning("refused %s", _shown(text, 400))
        else:
            self.unlogged += 1

    def flush(self, now: float | None = None) -> None:
        """Log the count of refusals not logged one by one; a new interval begins."""
        now = self.clock() if now is None else now
        if self.unlogged:
            log.warning("refused %d more requests in the last %.0f s (not logged one by one)",
                        self.unlogged, now - self.since)  # fmt: skip
        self.since, self.logged, self.unlogged = now, 0, 0


def _shown(text: str, limit: int = SHOWN) -> str:
    """``text`` cut to ``limit`` characters (what a request sent is repeated only so far)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def json_depth(body: bytes, limit: int) -> int:
    """How deep the arrays and objects of the JSON text ``body`` nest, counted up to
    ``limit + 1`` (a scan of the brackets outside strings: nothing is parsed)."""
    depth = deepest = 0
    in_string = escaped = False
    for byte in body:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):  # [ {
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    break
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return deepest


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


_INTEGER = re.compile(r"-?[0-9]{1,19}")
_DECIMAL = re.compile(r"[0-9]{1,6}(\.[0-9]{0,6})?")


class Server:
    """The page's server for one session, run in its own thread (``start`` / ``stop``)."""

    def __init__(self, session: Session, host: str = "127.0.0.1", port: int = 0,
                 allow_remote: bool = False) -> None:  # fmt: skip
        self.check_host(host, allow_remote)
        self.session = session
        self.host, self.port = host, port
        self.remote = not is_loopback(host)
        self.token = secrets.token_urlsafe(24)
        self.allowed_hosts: set[str] | None = None
        self._messages = Bucket(MESSAGES_PER_S, MESSAGE_BURST)
        self._requests = Bucket(REQUESTS_PER_S, REQUEST_BURST)
        self.refusals = RefusalLog()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Event | None = None
        self._stopping: asyncio.Event | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    @staticmethod
    def check_host(host: str, allow_remote: bool) -> None:
        """ValueError for a non-loopback ``host`` unless ``allow_remote``."""
        if not is_loopback(host) and not allow_remote:
            raise ValueError(
                f"--host {host!r} is not a loopback address; add --allow-remote to listen there "
                "(anyone who can reach it and has the address can teach)"
            )

    # -- start / stop -------------------------------------------------------------------------

    @property
    def url(self) -> str:
        shown = self.host if not self.host.startswith(("0.0.0.0", "::")) else "127.0.0.1"
        if ":" in shown and not shown.startswith("["):
            shown = f"[{shown}]"
        return f"http://{shown}:{self.port}/{self.token}/"

    def start(self) -> str:
        """Listen; returns the page's address (with its token)."""
        self._thread = threading.Thread(target=self._serve, name="sgxcs-teach-web", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error
        return self.url

    def stop(self) -> None:
        alive = self._thread is not None and self._thread.is_alive()
        if self._loop is not None and self._stopping is not None and alive:
            self._loop.call_soon_threadsafe(self._stopping.set)
            self._thread.join(10)

    def _serve(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as e:  # start() reports it
            self._error = e
            self._ready.set()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._changed = asyncio.Event()
        self._stopping = asyncio.Event()
        app = web.Application(middlewares=[self._guard], client_max_size=MAX_BODY)
        app.router.add_route("*", "/{tail:.*}", self._dispatch)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        self.port = int(self._runner.addresses[0][1])
        if not self.remote:
            names = {self.host, "127.0.0.1", "localhost", "[::1]"}
            self.allowed_hosts = {f"{h}:{self.port}" for h in names}
        self.session.add_listener(self._notify)
        self._ready.set()
        try:
            await self._stopping.wait()
        finally:
            await self._runner.cleanup()
            self.refusals.flush()

    def _notify(self) -> None:
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._fire)
            except RuntimeError:  # the loop closed meanwhile
                pass

    def _fire(self) -> None:
        ev, self._changed = self._changed, asyncio.Event()
        ev.set()

    # -- the checks every request passes ----------------------------------------------------------

    @web.middleware
    async def _guard(self, request: web.Request, handler) -> web.StreamResponse:
        try:
            self._check(request)
            response = await handler(request)
        except Refused as e:
            self.refusals.refused(f"{_shown(request.method, 16)} {self._shown_path(request)} "
                                  f"from {request.remote}: {e}")  # fmt: skip
            response = web.json_response({"error": str(e)}, status=e.status)
        except web.HTTPException as e:  # aiohttp's own refusals, in the page's form
            self.refusals.refused(f"{_shown(request.method, 16)} {self._shown_path(request)} "
                                  f"from {request.remote}: {e.status} {e.reason}")  # fmt: skip
            response = web.json_response({"error": e.reason}, status=e.status)
        except Exception as e:  # a bug: said in the page's form, logged (bounded) without trace
            self.refusals.refused(f"{_shown(request.method, 16)} {self._shown_path(request)}: "
                                  f"failed ({type(e).__name__}: {e})")  # fmt: skip
            response = web.json_response(
                {"error": f"the server failed on this request ({type(e).__name__})"}, status=500
            )
        for k, v in HEADERS.items():
            response.headers[k] = v
        return response

    def _check(self, request: web.Request) -> None:
        host = request.headers.get("Host", "")
        if self.allowed_hosts is not None and host not in self.allowed_hosts:
            raise Refused(403, f"Host {_shown(repr(host))} is not this server's; expected one "
                          f"of {sorted(self.allowed_hosts)}")  # fmt: skip
        origin = request.headers.get("Origin")
        if origin is not None and origin != f"http://{host}":
            raise Refused(403, f"Origin {_shown(repr(origin))} is not this page's "
                          f"(http://{_shown(host)})")  # fmt: skip
        site = request.headers.get("Sec-Fetch-Site")
        if site is not None and site not in ("same-origin", "none"):
            raise Refused(403, f"a {_shown(site)} request (Sec-Fetch-Site); only the page may "
                          "ask")  # fmt: skip
        parts = request.path.split("/", 2)
        given = parts[1] if len(parts) > 1 else ""
        if len(parts) < 3 or not hmac.compare_digest(given.encode(), self.token.encode()):
            raise Refused(403, "wrong or missing token: open the address that sgxcs teach "
                          "printed")  # fmt: skip
        if not self._requests.take():
            raise Refused(429, "too many requests; slow down")

    def _shown_path(self, request: web.Request) -> str:
        """The request's path with the token hidden (the log never holds it, nor a guess)."""
        parts = request.path.split("/", 2)
        if len(parts) < 3 or not hmac.compare_digest(parts[1].encode(), self.token.encode()):
            return "(a path without the token)"
        return f"/<token>/{parts[2]}"[:200]

    # -- routes -------------------------------------------------------------------------------

    async def _dispatch(self, request: web.Request) -> web.StreamResponse:
        rest = request.path.split("/", 2)[2]
        if rest in STATIC:
            self._method(request, "GET")
            self._query(request, {})
            name, kind = STATIC[rest]
            body = resources.files(__package__).joinpath("static", name).read_bytes()
            return web.Response(body=body, content_type=kind, charset="utf-8")
        if rest == "api/state":
            self._method(request, "GET")
            return await self._state(request)
        if rest == "api/message":
            self._method(request, "POST")
            self._query(request, {})
            return await self._message(request)
        raise Refused(404, f"no such address: /{_shown(rest)}")

    def _method(self, request: web.Request, method: str) -> None:
        if request.method != method:
            raise Refused(405, f"{_shown(request.method, 16)} is not allowed here; expected "
                          f"{method}")  # fmt: skip

    @staticmethod
    def _query(request: web.Request, allowed: dict[str, str]) -> dict[str, str]:
        """The query parameters of ``request``: each one of ``allowed`` (name -> what it is),
        given at most once; anything else is refused naming it."""
        query = request.query
        for key in query:
            if key not in allowed:
                expected = (f"expected some of {sorted(allowed)}" if allowed
                            else "this address takes none")  # fmt: skip
                raise Refused(400, f"unknown query parameter {_shown(repr(key), 40)}; {expected}")
            if len(query.getall(key)) > 1:
                raise Refused(400, f"query parameter {key!r} given more than once")
        return {key: query[key] for key in query}

    async def _state(self, request: web.Request) -> web.Response:
        query = self._query(request, {"since": "a version", "wait": "seconds"})
        since = _version(query.get("since", "-1"))
        wait = _seconds(query.get("wait", "20"))
        deadline = self._loop.time() + wait
        while self.session.version <= since and not self._stopping.is_set():
            ev = self._changed
            if self.session.version > since:
                break
            left = deadline - self._loop.time()
            if left <= 0:
                break
            try:
                await asyncio.wait_for(ev.wait(), left)
            except TimeoutError:
                break
        return web.json_response(self.session.snapshot())

    async def _message(self, request: web.Request) -> web.Response:
        if not self._messages.take():
            raise Refused(429, f"too many messages (more than {MESSAGES_PER_S:g} a second); "
                          "this one was not used")  # fmt: skip
        if request.content_type != "application/json":
            raise Refused(415, f"Content-Type {request.content_type!r}; expected "
                          "application/json")  # fmt: skip
        try:
            body = await request.read()
        except web.HTTPRequestEntityTooLarge:
            raise Refused(413, f"the message is too long; at most {MAX_BODY} bytes") from None
        if json_depth(body, MAX_DEPTH) > MAX_DEPTH:
            raise Refused(400, f"the message nests deeper than {MAX_DEPTH} levels; expected one "
                          "flat JSON object")  # fmt: skip
        try:
            msg: Any = json.loads(body, parse_constant=_no_constant)
        except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError too
            raise Refused(400, f"the message is not JSON ({_shown(str(e))})") from None
        try:
            result = self.session.message(msg)
        except MessageError as e:
            raise Refused(e.status, str(e)) from None
        return web.json_response(result)


def _version(text: str) -> int:
    """``since``: the snapshot version the page has (-1: none yet)."""
    if not _INTEGER.fullmatch(text) or not -1 <= int(text) <= MAX_VERSION:
        raise Refused(400, f"since={_shown(repr(text), 40)}: expected a version, an integer in "
                      f"-1..{MAX_VERSION}")  # fmt: skip
    return int(text)


def _seconds(text: str) -> float:
    """``wait``: how long the long-poll may wait, a plain decimal in 0..MAX_WAIT_S."""
    if not _DECIMAL.fullmatch(text) or not 0.0 <= float(text) <= MAX_WAIT_S:
        raise Refused(400, f"wait={_shown(repr(text), 40)}: expected seconds, a finite number in "
                      f"0..{MAX_WAIT_S:g}")  # fmt: skip
    return float(text)
