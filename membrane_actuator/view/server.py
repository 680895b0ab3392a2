"""The live view: a page in a browser that follows a stream (``stream --view``).

    python cli.py stream ... --view              # http://127.0.0.1:8050/
    python cli.py stream ... --view 0.0.0.0:8050 # any address: a token in the URL

The server is the standard library's ThreadingHTTPServer on a daemon thread of the
stream's own process; it reads the stream's log as the stream writes it (the world's
``view_rows``: rows below ``n`` are complete), and pushes what is new ten times a
second to each open page as server-sent events. It has three doors and no others:
``GET /`` (the page, live.html, which loads nothing else), ``GET /events`` (the
events) and ``POST /vent`` ("vent now": the process is sent SIGINT, so the stream
ends exactly as Ctrl-C ends it: every channel vented, read back, the log written,
exit 130). Nothing it serves can raise a pressure or change a setting.

Access: on a loopback address no token is needed unless one is given; on any other
address every request needs the token (``?token=``; generated, as notebook servers
do, unless ``--view-token`` gives one), and a request without it gets 403.
"""
from __future__ import annotations

import html
import ipaddress
import json
import math
import os
import re
import secrets
import signal
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from urllib.parse import parse_qs, urlsplit

import numpy as np

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8050
PUSH_HZ = 10.0  # events a second to each page (the issue asks at least 5)
MAX_POINTS = 40  # rows a push carries at most (a fast stream's decimated to these)
FINAL_WAIT_S = 1.5  # how long the end waits for each open page to hear it
WINDOW_S = 20.0  # the page's plots' span (live.html takes it from here)


class ViewError(ValueError):
    """An address or token the view cannot serve with (the command line's exit 2)."""


def parse_address(text: str | None) -> tuple[str, int]:
    """Give (host, port) of ``[HOST:]PORT`` (a bare ``--view``: 127.0.0.1:8050).

    An IPv6 host in brackets (``[::1]:8050``); port 0 takes a free one.
    """
    if text is None or text == "":
        return DEFAULT_HOST, DEFAULT_PORT
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = DEFAULT_HOST, text
    host = host.strip("[]") or DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        raise ViewError(f"--view {text!r}: [HOST:]PORT, the port a number (a bare --view "
                        f"serves {DEFAULT_HOST}:{DEFAULT_PORT})") from None
    if not 0 <= number <= 65535:
        raise ViewError(f"--view {text!r}: port {number} is outside 0-65535")
    return host, number


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _numbers(values) -> list:
    """JSON's numbers of a column: NaN and infinities as null, six significant figures."""
    out = []
    for v in values:
        v = float(v)
        out.append(float(f"{v:.6g}") if math.isfinite(v) else None)
    return out


class LiveView:
    """A live page of one stream, served while it runs.

    Parameters
    ----------
    host, port : str, int
        Where to serve (port 0: a free one, ``url`` says which).
    token : str, optional
        The token every request must carry (default: none on a loopback address, a new
        one on any other).
    title : str
        What the page says it shows (the stream's port and what it drives).
    log : callable
        Where the view's own lines go (the URL, a vent pressed): stderr by default.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 token: str | None = None, title: str = "stream", log=None) -> None:
        if token is not None and not re.fullmatch(r"[A-Za-z0-9._~-]{8,200}", token):
            raise ViewError(f"--view-token {token!r}: 8 to 200 of the characters a URL "
                            "carries as they are (letters, digits, . _ ~ -)")
        if token is None and not is_loopback(host):
            token = secrets.token_urlsafe(18)
        self.token, self.title = token, title
        self.log = log or (lambda m: print(m, file=sys.stderr, flush=True))
        self.vent_requested = threading.Event()
        self.world = None
        self.ticks = 0
        self.ended: dict | None = None  # {"text": ..., "status": ...} once the stream ends
        self._end_text: str | None = None
        self._heard_end = threading.Event()
        self._pages = 0  # pages open on the events
        self._lock = threading.Lock()
        view = self

        class Handler(_Handler):
            live = view
        try:
            self.server = ThreadingHTTPServer((host, port), Handler)
        except OSError as exc:
            raise ViewError(f"--view {host}:{port}: cannot serve there ({exc.strerror or exc})"
                            ) from None
        self.server.daemon_threads = True
        self.host = host
        self.port = self.server.server_address[1]
        self._thread = threading.Thread(target=self.server.serve_forever,
                                        kwargs={"poll_interval": 0.1}, daemon=True,
                                        name="live view")

    @property
    def url(self) -> str:
        """The page's address, with its token where one is needed."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    def start(self) -> LiveView:
        """Serve from now on (a daemon thread); say where."""
        self._thread.start()
        self.log(f"live view: {self.url}")
        return self

    def attach(self, world, ticks: int) -> None:
        """Follow ``world``'s log (its ``view_rows``, ``n``, ``late``) of ``ticks`` ticks."""
        self.world, self.ticks = world, int(ticks)

    def ended_with(self, text: str) -> None:
        """Note how the stream ended (its stop's words), for the page's last event."""
        self._end_text = text

    def finish(self, status: int, text: str | None = None) -> None:
        """Tell every open page how the stream ended and its exit status, then stop serving.

        The words ``text``, or the stream's own (``ended_with``), or that it stopped before
        its first tick. Waits up to FINAL_WAIT_S for the open pages to hear it.
        """
        text = text or self._end_text or "stopped before its first tick"
        with self._lock:
            self.ended = {"text": text, "status": int(status)}
            pages = self._pages
        if pages:
            self._heard_end.wait(FINAL_WAIT_S)
        if self._thread.is_alive():  # (a view never started has no loop to stop)
            self.server.shutdown()
        self.server.server_close()

    # ---------------------------------------------------------------- what a page is sent
    def event(self, cursor: int) -> tuple[dict, int]:
        """Give the event for a page that has seen the log up to ``cursor``, and the new one."""
        world = self.world
        state = {"title": self.title, "ticks": self.ticks, "window_s": WINDOW_S,
                 "ended": self.ended, "venting": self.vent_requested.is_set()}
        if world is None:
            return {**state, "n": 0, "rows": None}, cursor
        n = int(world.n)
        state.update(n=n, late=int(world.late), duration=_finite(world.duration))
        if n <= cursor:
            return {**state, "rows": None}, cursor
        # a page that joins late gets the window, not the whole run
        period = world.duration / max(self.ticks - 1, 1) if math.isfinite(world.duration) \
            else 0.0
        if period > 0.0:
            cursor = max(cursor, n - int(WINDOW_S / period) - 1)
        rows = world.view_rows(cursor, n)
        pick = np.arange(len(rows["t"]))
        if pick.size > MAX_POINTS:  # decimated (linspace ends on the last row: kept)
            pick = np.unique(np.linspace(0, pick.size - 1, MAX_POINTS).astype(int))
        out = {"t": _numbers(np.asarray(rows["t"])[pick]),
               "channels": {name: {c: _numbers(np.asarray(v)[pick]) for c, v in cols.items()}
                            for name, cols in rows["channels"].items()}}
        for key in ("trial", "stage"):
            if rows[key] is not None:
                last = rows[key][len(rows["t"]) - 1]
                out[key] = str(last) if key == "stage" else int(last)
        return {**state, "rows": out}, n

    def page(self) -> tuple[bytes, str]:
        """Give the page (live.html), the token and the title in it, and its script's nonce."""
        text = resources.files("membrane_actuator.view").joinpath("live.html").read_text(
            encoding="utf-8")
        nonce = secrets.token_urlsafe(12)
        text = (text.replace("{{TITLE}}", html.escape(self.title))
                .replace("{{TOKEN}}", self.token or "")
                .replace("{{NONCE}}", nonce))
        return text.encode("utf-8"), nonce

    def vent(self, client: str) -> None:
        """"vent now": the stream ends as Ctrl-C ends it (SIGINT to this process), once."""
        if self.vent_requested.is_set():
            return
        self.vent_requested.set()
        self.log(f"live view: vent now pressed (from {client})")
        os.kill(os.getpid(), signal.SIGINT)


def _finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


class _Handler(BaseHTTPRequestHandler):
    """The three doors (the module docstring); anything else 404, any other method 405."""

    live: LiveView
    server_version = "membrane-actuator-view"
    protocol_version = "HTTP/1.1"

    def log_message(self, format, *args) -> None:  # noqa: A002 (http.server's name)
        """Quiet: the stream's terminal is its status line's."""

    def _allowed(self) -> bool:
        token = self.live.token
        if token is None:
            return True
        given = parse_qs(urlsplit(self.path).query).get("token", [""])[0]
        return secrets.compare_digest(given.encode(), token.encode())

    def _send(self, code: int, body: bytes, kind: str = "text/plain; charset=utf-8",
              extra: dict | None = None) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _refuse(self) -> bool:
        if self._allowed():
            return False
        self._send(403, b"403: this view needs its token (the URL the stream printed)\n")
        return True

    def do_GET(self) -> None:
        """Serve the page, or its events."""
        path = urlsplit(self.path).path
        if self._refuse():
            return
        if path == "/":
            body, nonce = self.live.page()
            # nothing from anywhere but this server: the page's own script and styles
            policy = (f"default-src 'none'; script-src 'nonce-{nonce}'; style-src "
                      "'unsafe-inline'; connect-src 'self'; img-src 'self' data:")
            self._send(200, body, "text/html; charset=utf-8",
                       {"Content-Security-Policy": policy})
        elif path == "/events":
            self._events()
        else:
            self._send(404, b"404: the live view serves /, /events and POST /vent\n")

    def do_POST(self) -> None:
        """"vent now", the page's one action."""
        path = urlsplit(self.path).path
        if self._refuse():
            return
        if path != "/vent":
            self._send(404, b"404: the one action is POST /vent\n")
            return
        self.live.vent(self.client_address[0])
        self._send(202, b'{"venting": true}\n', "application/json")

    def _other(self) -> None:
        self._send(405, b"405: the live view reads; its one action is POST /vent\n",
                   extra={"Allow": "GET, POST"})

    do_PUT = do_DELETE = do_PATCH = _other

    def _events(self) -> None:
        live = self.live
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        with live._lock:
            live._pages += 1
        cursor = 0
        try:
            while True:
                event, cursor = live.event(cursor)
                self.wfile.write(b"data: " + json.dumps(event).encode() + b"\n\n")
                self.wfile.flush()
                if event["ended"] is not None:
                    live._heard_end.set()
                    return
                time.sleep(1.0 / PUSH_HZ)
        except (BrokenPipeError, ConnectionResetError, OSError):
            return
        finally:
            with live._lock:
                live._pages -= 1
