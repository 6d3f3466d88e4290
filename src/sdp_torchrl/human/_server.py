"""The labelling web app: a small stdlib HTTP server that a participant's browser talks to."""

from __future__ import annotations

import hmac
import json
import re
import secrets
import threading
import time
import traceback
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from sdp_torchrl.human._journal import (
    CHOICES,
    AlreadyAnsweredError,
    AnswerJournal,
    is_duration,
    open_private,
)
from sdp_torchrl.human._page import PAGE_HTML
from sdp_torchrl.human._texts import StudyTexts

_MAX_BODY = 4096
_CLIP_NAME = re.compile(r"^[A-Za-z0-9_]+\.mp4$")
_RANGE = re.compile(r"^bytes=(\d*)-(\d*)$")
# Seconds a connection may sit idle mid-request (a body that never comes) before it is
# dropped; a browser sends a whole request at once.
REQUEST_TIMEOUT_S = 30.0


class _Server(ThreadingHTTPServer):
    """A threading HTTP server whose handler errors go to the app's log, not stderr.

    The stdlib prints every exception of a handler (a client that hung up: BrokenPipe) as
    a traceback on stderr, which is the training console here.
    """

    app: Any
    daemon_threads = True

    def handle_error(self, request: Any, client_address: Any) -> None:
        self.app.log(f"error while serving {client_address[0]}:\n"
                     f"{traceback.format_exc().rstrip()}")


def serve_in_thread(app: Any, handler: type[BaseHTTPRequestHandler], host: str, port: int,
                    name: str) -> ThreadingHTTPServer:
    """Serves ``handler`` bound to ``app`` (its ``app`` attribute) from a daemon thread.

    Each connection times out after ``app.request_timeout_s`` seconds without data, and a
    handler's errors go to ``app.log``.
    """
    bound = type(f"_Bound{handler.__name__}", (handler,),
                 {"app": app, "timeout": app.request_timeout_s})
    server = type("_BoundServer", (_Server,), {"app": app})
    httpd = server((host, int(port)), bound)
    threading.Thread(target=httpd.serve_forever, name=name, daemon=True).start()
    return httpd


class _LocalApp:
    """What the local web apps share: a secret token, a daemon server thread, a log file.

    A subclass sets ``host``, ``port``, ``token``, ``log_file``, ``_lock`` and
    ``_httpd = None`` in its ``__init__``, and names its request handler and thread.
    """

    _handler: type[BaseHTTPRequestHandler]
    _thread_name: str
    host: str
    port: int
    token: str
    log_file: Path
    _lock: threading.Lock
    _httpd: ThreadingHTTPServer | None
    request_timeout_s: float = REQUEST_TIMEOUT_S

    @property
    def url(self) -> str:
        """The page's address, token included."""
        return f"http://{self.host}:{self.port}/?token={self.token}"

    @property
    def running(self) -> bool:
        return self._httpd is not None

    def start(self) -> str:
        """Starts serving in a daemon thread (once); returns :attr:`url`."""
        if self._httpd is None:
            self._httpd = serve_in_thread(self, self._handler, self.host, self.port,
                                          self._thread_name)
            self.port = self._httpd.server_address[1]
        return self.url

    def _shutdown(self) -> None:
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None

    def check_token(self, given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), self.token.encode())

    def log(self, line: str) -> None:
        """Appends ``line`` to :attr:`log_file` (0600), the secret token blanked out."""
        line = line.replace(self.token, "<token>")
        with self._lock, open_private(self.log_file, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")


@dataclass
class _Item:
    """One pair of clips on the page: a real query (int id) or a practice pair (str id)."""

    id: int | str
    clips: tuple[str, str]

    def as_json(self, token: str, answered: bool = False) -> dict[str, Any]:
        return {"id": self.id, "answered": answered,
                "clips": [f"/clips/{name}?token={token}" for name in self.clips]}


@dataclass
class _Session:
    number: int
    items: list[_Item]
    started: float = field(default_factory=time.time)
    last_answer: float = 0.0
    done: threading.Event = field(default_factory=threading.Event)


class LabelServer(_LocalApp):
    """Serves clips and the labelling page, and writes each answer to the journal.

    Every request must carry the run's secret token (``?token=`` or an ``X-Token``
    header), else 403. Clips are served only from ``clips_dir`` by plain file name; an
    answer must name a query of the current session that has no answer yet (404 / 409
    otherwise), and malformed bodies get 400, 411, 413 or 415.

    Requests are logged to ``server.log`` beside ``clips_dir`` (paths without their query
    string, the token blanked out, the file 0600), and so are a handler's errors (a client
    that hung up), which stay off the training console. A connection that sends nothing
    for :attr:`request_timeout_s` seconds mid-request is dropped.

    Args:
        clips_dir: folder of the mp4 clips; nothing outside it is ever served.
        journal: where answers are written (before anyone else hears of them).
        texts: instructions and advice shown on the page.
        env_id: the task (shown on the page).
        participant: written into every answer line.
        host: address to bind; ``127.0.0.1`` keeps the app local to this machine.
        port: TCP port; 0 picks a free one.
        token: the secret; a fresh random one if None.
        layout: ``"sequential"`` (one clip, then the other) or ``"side_by_side"``.
        practice_done_file: a file whose presence means the practice round is done.

    Examples:
        >>> import tempfile, pathlib
        >>> from sdp_torchrl.human import AnswerJournal, study_texts
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> server = LabelServer(d, AnswerJournal(d / "a.jsonl"),
        ...                      study_texts("dmc:cartpole-swingup"), "dmc:cartpole-swingup",
        ...                      port=0)
        >>> server.start().startswith("http://127.0.0.1:")
        True
        >>> server.close()
    """

    def __init__(
        self,
        clips_dir: str | Path,
        journal: AnswerJournal,
        texts: StudyTexts,
        env_id: str,
        *,
        participant: str = "anonymous",
        host: str = "127.0.0.1",
        port: int = 8765,
        token: str | None = None,
        layout: str = "sequential",
        practice_done_file: str | Path | None = None,
    ) -> None:
        if layout not in ("sequential", "side_by_side"):
            raise ValueError(f"layout must be 'sequential' or 'side_by_side', got {layout!r}.")
        self.clips_dir = Path(clips_dir).resolve()
        self.clips_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
        self.journal, self.texts, self.env_id = journal, texts, env_id
        self.participant, self.layout = participant, layout
        self.host, self.port = host, int(port)
        self.token = token or secrets.token_urlsafe(18)
        self.practice_done_file = Path(practice_done_file) if practice_done_file else None
        self.practice: list[_Item] = []
        self.preparing: tuple[int, int] | None = None  # (clips rendered, clips to render)
        self._session: _Session | None = None
        self._lock = threading.Lock()
        self._httpd: ThreadingHTTPServer | None = None
        self.log_file = self.clips_dir.parent / "server.log"

    # ----------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Stops the server; a session being waited on is released (see :meth:`wait`)."""
        self._shutdown()
        with self._lock:
            if self._session is not None:
                self._session.done.set()

    # ----------------------------------------------------------------- sessions
    @property
    def practice_done(self) -> bool:
        return self.practice_done_file is not None and self.practice_done_file.exists()

    def open_session(self, number: int, items: list[tuple[int, tuple[str, str]]]) -> None:
        """Shows the queries ``items`` (query id, clip file names) to the participant."""
        session = _Session(number, [_Item(int(i), clips) for i, clips in items])
        with self._lock:
            self.preparing = None
            self._session = session
            if all(item.id in self.journal for item in session.items):
                session.done.set()

    def wait(self, timeout: float | None = None, poll: float = 0.25) -> bool:
        """Blocks until every query of the session is answered; False on timeout or close."""
        with self._lock:
            session = self._session
        if session is None:
            return True
        deadline = None if timeout is None else time.monotonic() + timeout
        # Short waits in a loop so Ctrl-C reaches the training process promptly.
        while not session.done.wait(poll):
            if deadline is not None and time.monotonic() > deadline:
                return False
        return self.running and all(item.id in self.journal for item in session.items)

    def end_session(self) -> None:
        """Back to the waiting screen (training runs until the next session)."""
        with self._lock:
            self._session = None

    # ----------------------------------------------------------------- requests
    def state(self) -> dict[str, Any]:
        with self._lock:
            session = self._session
            queries = [] if session is None else [
                item.as_json(self.token, item.id in self.journal) for item in session.items]
            phase = ("labelling" if session is not None
                     else "preparing" if self.preparing is not None else "waiting")
            return {
                "phase": phase, "env_id": self.env_id, "participant": self.participant,
                "layout": self.layout, "session": None if session is None else session.number,
                "session_started": None if session is None else session.started,
                "server_time": time.time(), "queries": queries,
                "preparing": self.preparing,
                "practice": [item.as_json(self.token) for item in self.practice],
                "practice_done": self.practice_done or not self.practice,
                "instructions": list(self.texts.instructions), "advice": list(self.texts.advice),
            }

    def answer(self, body: Any) -> tuple[int, dict[str, Any]]:
        """Validates and records one answer; returns (HTTP status, JSON reply)."""
        if not isinstance(body, dict):
            return 400, {"error": "the body must be a JSON object"}
        query_id, choice = body.get("query_id"), body.get("choice")
        if type(query_id) is not int:
            return 400, {"error": "query_id must be an integer"}
        if choice not in CHOICES:
            return 400, {"error": f"choice must be one of {sorted(CHOICES)}"}
        client_time = body.get("time_taken_s")
        if client_time is not None and not is_duration(client_time):
            return 400, {"error": "time_taken_s must be a finite number >= 0"}
        with self._lock:
            session = self._session
            if session is None or query_id not in {item.id for item in session.items}:
                return 404, {"error": f"query {query_id} is not in the current session"}
            now = time.time()
            since = now - max(session.started, session.last_answer)
            # The page's clock measures from when the query was shown; it cannot exceed
            # the session's length, whatever a client claims.
            taken = since if client_time is None else min(float(client_time), now - session.started)
            try:
                self.journal.record(query_id, choice, time_taken_s=taken,
                                    server_time_s=since, session=session.number,
                                    participant=self.participant)
            except AlreadyAnsweredError:
                return 409, {"error": f"query {query_id} is answered already"}
            session.last_answer = now
            remaining = sum(item.id not in self.journal for item in session.items)
            if remaining == 0:
                session.done.set()
        return 200, {"ok": True, "remaining": remaining}

    def mark_practice_done(self) -> None:
        if self.practice_done_file is not None:
            self.practice_done_file.parent.mkdir(parents=True, exist_ok=True)
            with open_private(self.practice_done_file, "w", encoding="utf-8") as handle:
                handle.write(json.dumps({"done": True}) + "\n")

    def clip_path(self, name: str) -> Path | None:
        """The clip file ``name`` inside :attr:`clips_dir`, or None."""
        if not _CLIP_NAME.match(name):
            return None
        path = (self.clips_dir / name).resolve()
        if not path.is_relative_to(self.clips_dir) or not path.is_file():
            return None
        return path



class _Handler(BaseHTTPRequestHandler):
    app: LabelServer
    server_version = "sdp-label"
    sys_version = ""

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (stdlib's name)
        # Requests go to the run's server.log, not the training console (app.log also
        # blanks the token out of what the stdlib logs, e.g. a malformed request line).
        self.app.log(f"{self.log_date_time_string()} {self.address_string()} {format % args}")

    def log_request(self, code: int | str = "-", size: int | str = "-") -> None:
        # The path without its query string: the token is in the query, and the log is
        # not the place for it.
        path = urlsplit(getattr(self, "path", "")).path
        code = getattr(code, "value", code)
        self.log_message('"%s %s" %s %s', getattr(self, "command", None) or "-", path, code,
                         size)

    def _send(self, status: int, body: bytes, content_type: str,
              headers: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        # The token is in the URL: never hand it to another site.
        self.send_header("Referrer-Policy", "no-referrer")
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, payload: dict[str, Any]) -> None:
        self._send(status, json.dumps(payload).encode(), "application/json")

    def _authorised(self) -> tuple[bool, str]:
        parts = urlsplit(self.path)
        token = self.headers.get("X-Token") or parse_qs(parts.query).get("token", [None])[0]
        if not self.app.check_token(token):
            self._json(HTTPStatus.FORBIDDEN, {"error": "missing or wrong token"})
            return False, parts.path
        return True, parts.path

    def _get_path(self) -> str | None:
        """The path of an authorised GET; None once a reply (favicon, 403) is sent."""
        if urlsplit(self.path).path == "/favicon.ico":  # browsers ask without the token
            self._send(204, b"", "image/x-icon")
            return None
        ok, path = self._authorised()
        return path if ok else None

    def do_GET(self) -> None:  # noqa: N802 (stdlib's name)
        path = self._get_path()
        if path is None:
            return
        if path == "/":
            self._send(200, PAGE_HTML.encode("utf-8"), "text/html; charset=utf-8")
        elif path == "/api/state":
            self._json(200, self.app.state())
        elif path.startswith("/clips/"):
            clip = self.app.clip_path(unquote(path[len("/clips/"):]))
            if clip is None:
                self._json(404, {"error": "no such clip"})
            else:
                self._send_file(clip)
        else:
            self._json(404, {"error": "not found"})

    do_HEAD = do_GET

    def _send_file(self, path: Path) -> None:
        data = path.read_bytes()
        match = _RANGE.match(self.headers.get("Range", "").strip())
        if match and (match.group(1) or match.group(2)):
            # Browsers fetch video by byte ranges to seek (replay).
            first, last = match.groups()
            if first:
                start, end = int(first), min(int(last) if last else len(data) - 1, len(data) - 1)
            else:
                start, end = max(len(data) - int(last), 0), len(data) - 1
            if start > end or start >= len(data):
                self._send(416, b"", "video/mp4", {"Content-Range": f"bytes */{len(data)}"})
                return
            self._send(206, data[start:end + 1], "video/mp4",
                       {"Content-Range": f"bytes {start}-{end}/{len(data)}",
                        "Accept-Ranges": "bytes"})
        else:
            self._send(200, data, "video/mp4", {"Accept-Ranges": "bytes"})

    def _read_json(self) -> tuple[bool, Any]:
        """Reads a small JSON body; on a bad one, replies 400/411/413/415 and gives False."""
        length = self.headers.get("Content-Length")
        if length is None or not length.isdigit():
            self._json(411, {"error": "Content-Length required"})
            return False, None
        if int(length) > _MAX_BODY:
            self._json(413, {"error": f"body over {_MAX_BODY} bytes"})
            return False, None
        if not self.headers.get("Content-Type", "").startswith("application/json"):
            self._json(415, {"error": "send application/json"})
            return False, None
        try:
            return True, json.loads(self.rfile.read(int(length)) or b"null")
        except (ValueError, UnicodeDecodeError):
            self._json(400, {"error": "the body is not JSON"})
            return False, None

    def do_POST(self) -> None:  # noqa: N802 (stdlib's name)
        ok, path = self._authorised()
        if not ok:
            return
        if path not in ("/api/answer", "/api/practice_done"):
            self._json(404, {"error": "not found"})
            return
        ok, body = self._read_json()
        if not ok:
            return
        if path == "/api/practice_done":
            self.app.mark_practice_done()
            self._json(200, {"ok": True})
            return
        status, reply = self.app.answer(body)
        self._json(status, reply)

    def _method_not_allowed(self) -> None:
        self._json(405, {"error": "method not allowed"})

    do_PUT = do_DELETE = do_PATCH = _method_not_allowed


LabelServer._handler, LabelServer._thread_name = _Handler, "sdp-label-server"
