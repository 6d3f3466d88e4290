"""The labelling web app: a small stdlib HTTP server that a participant's browser talks to."""

from __future__ import annotations

import hashlib
import hmac
import json
import re
import secrets
import socket
import threading
import time
import traceback
import warnings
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
from sdp_torchrl.human._survey import survey_questions
from sdp_torchrl.human._texts import StudyTexts

_MAX_BODY = 4096
_CLIP_NAME = re.compile(r"^[A-Za-z0-9_]+\.mp4$")
# At most 15 digits a bound: a clip is far smaller, and int() of thousands of digits raises.
_RANGE = re.compile(r"^bytes=(\d{0,15})-(\d{0,15})$")
_NONCE = re.compile(r"^[0-9a-f]{4,64}$")
# Addresses that bind every interface: the page is then open to the network.
_WILDCARD_HOSTS = {"", "0.0.0.0", "::"}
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


def sign(token: str, *parts: str | bytes) -> str:
    """HMAC-SHA256 under ``token`` of ``parts`` joined by newlines, as hex.

    The labelling page computes the same (in JavaScript) to tell the study's server from
    another program on its port, and to sign its requests without ever sending the token.
    """
    message = b"\n".join(p if isinstance(p, bytes) else p.encode("utf-8") for p in parts)
    return hmac.new(token.encode("utf-8"), message, hashlib.sha256).hexdigest()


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
    server_nonce: str = ""

    @property
    def url(self) -> str:
        """The page's address, token included (on this machine, for a wildcard host)."""
        host = {"": "127.0.0.1", "0.0.0.0": "127.0.0.1", "::": "[::1]"}.get(self.host,
                                                                          self.host)
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}/?token={self.token}"

    @property
    def running(self) -> bool:
        return self._httpd is not None

    def start(self) -> str:
        """Starts serving in a daemon thread (once); returns :attr:`url`.

        A wildcard host (``0.0.0.0``, ``::``, ``""``) serves every network this machine is
        on: a warning says so, and names the address other machines would use.
        """
        if self._httpd is None:
            self._httpd = serve_in_thread(self, self._handler, self.host, self.port,
                                          self._thread_name)
            self.port = self._httpd.server_address[1]
            self.server_nonce = secrets.token_hex(16)
            if self.host in _WILDCARD_HOSTS:
                warnings.warn(
                    f"host={self.host!r}: the page is open to the network, and the token is "
                    "its only guard (anyone who learns the URL can answer). Give the URL to "
                    "the participant only; from another machine it is "
                    f"http://{socket.gethostname()}:{self.port}/?token=<token>. Keep "
                    "host=127.0.0.1 unless the participant sits at another machine.",
                    UserWarning, stacklevel=2)
        return self.url

    def _shutdown(self) -> None:
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None

    def check_token(self, given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), self.token.encode())

    def hello(self, client_nonce: str) -> tuple[int, dict[str, Any]]:
        """Proves to a page that this server holds the token: an HMAC of the page's nonce.

        The page sends nothing else until the proof checks out, so a program that took the
        port after this server stopped never learns the token nor gets an answer.
        """
        if not _NONCE.match(client_nonce):
            return 400, {"error": "c must be 4-64 lowercase hex digits"}
        return 200, {"server_nonce": self.server_nonce,
                     "proof": sign(self.token, "srv", client_nonce, self.server_nonce)}

    def check_signature(self, header: str, method: str, target: str,
                        body: bytes) -> tuple[int, str | None]:
        """Checks an ``X-Auth`` header (``server nonce.client nonce.HMAC``) of a request.

        Returns (200, the client nonce) when it is valid, (401, client nonce) when it was
        made for another server (a restarted one: the page asks :meth:`hello` again), and
        (403, None) otherwise.
        """
        parts = header.split(".")
        if len(parts) != 3 or not _NONCE.match(parts[1]):
            return 403, None
        server_nonce, client_nonce, mac = parts
        expected = sign(self.token, "req", server_nonce, method, target, client_nonce, body)
        if not hmac.compare_digest(mac.encode(), expected.encode()):
            return 403, None
        if not hmac.compare_digest(server_nonce.encode(), self.server_nonce.encode()):
            return 401, client_nonce
        return 200, client_nonce

    def clip_key(self, name: str) -> str:
        """The key that lets a page fetch clip ``name`` without sending the token."""
        return sign(self.token, "clip", name)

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

    def as_json(self, app: _LocalApp, answered: bool = False) -> dict[str, Any]:
        # A key per clip, not the token: a video request goes wherever the port leads.
        return {"id": self.id, "answered": answered,
                "clips": [f"/clips/{name}?key={app.clip_key(name)}" for name in self.clips]}


@dataclass
class _Session:
    number: int
    items: list[_Item]
    started: float = field(default_factory=time.time)
    first_shown: float | None = None  # when the page first fetched one of its clips
    last_answer: float = 0.0
    done: threading.Event = field(default_factory=threading.Event)

    @property
    def clock_start(self) -> float:
        """When the participant started on the session: its first clip shown, else its
        opening."""
        return self.started if self.first_shown is None else self.first_shown


class LabelServer(_LocalApp):
    """Serves clips and the labelling page, and writes each answer to the journal.

    Every request must carry the run's secret token (``?token=`` or an ``X-Token``
    header) or be signed with it (``X-Auth``: what the page does, so that it never sends
    the token to a program that took the port), else 403. The page first asks
    ``/api/hello`` for an HMAC of its nonce under the token, and sends nothing until that
    proof checks out; replies to signed requests carry an ``X-Proof`` HMAC too. Clips are
    served only from ``clips_dir`` by plain file name; an answer must name a query of the
    current session that has no answer yet (404 / 409 otherwise), and malformed bodies get
    400 (naming the field), 411, 413 or 415.

    One server can serve several runs in turn (a study's two runs, on one socket for the
    study's whole life): :meth:`attach` a run's clips and journal, :meth:`detach` them when
    the run ends; in between the page shows that the next part is coming. With
    :attr:`survey` set (a :class:`~sdp_torchrl.human.ParticipantForm`), the final screen
    shows the survey.

    Requests are logged to ``server.log`` beside ``clips_dir`` (paths without their query
    string, the token blanked out, the file 0600), and so are a handler's errors (a client
    that hung up), which stay off the training console. A connection that sends nothing
    for :attr:`request_timeout_s` seconds mid-request is dropped.

    Args:
        clips_dir: folder of the mp4 clips; nothing outside it is ever served. None: no run
            is attached yet (see :meth:`attach`).
        journal: where answers are written (before anyone else hears of them); None with
            ``clips_dir``.
        texts: instructions and advice shown on the page.
        env_id: the task (shown on the page).
        participant: written into every answer line.
        host: address to bind; ``127.0.0.1`` keeps the app local to this machine.
        port: TCP port; 0 picks a free one.
        token: the secret; a fresh random one if None.
        layout: ``"sequential"`` (one clip, then the other) or ``"side_by_side"``.
        practice_done_file: a file whose presence means the practice round is done.
        log_file: where requests are logged; ``server.log`` beside ``clips_dir`` if None.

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
        clips_dir: str | Path | None,
        journal: AnswerJournal | None,
        texts: StudyTexts,
        env_id: str,
        *,
        participant: str = "anonymous",
        host: str = "127.0.0.1",
        port: int = 8765,
        token: str | None = None,
        layout: str = "sequential",
        practice_done_file: str | Path | None = None,
        log_file: str | Path | None = None,
    ) -> None:
        self.host, self.port = host, int(port)
        self.token = token or secrets.token_urlsafe(18)
        self.texts, self.env_id, self.participant = texts, env_id, participant
        self.practice: list[_Item] = []
        self.preparing: tuple[int, int] | None = None  # (clips rendered, clips to render)
        # Where the participant is in the run: {"session", "sessions", "budget"}; the labels
        # so far are counted from the journal. None: not known (the page shows less).
        self.progress: dict[str, int] | None = None
        self.part: tuple[int, int] | None = None  # (this run, runs): a study's position
        self._next_part: tuple[int, int] | None = None  # the part the next attach starts
        self.next_session_at: float | None = None  # a guess, from the last wait
        self.run_done = False  # the run asks nothing more
        self.survey: Any = None  # a ParticipantForm, shown on the final screen
        self._session: _Session | None = None
        self._lock = threading.Lock()
        self._httpd: ThreadingHTTPServer | None = None
        self.clips_dir: Path | None = None
        self.journal: AnswerJournal | None = None
        if clips_dir is None and log_file is None:
            raise ValueError("a LabelServer without clips_dir has nowhere to log its requests: "
                             "pass log_file= (or clips_dir= and journal=)")
        # Where requests go while no run is attached (a study's page between its runs).
        self._home_log = Path(log_file) if log_file is not None else None
        if self._home_log is not None:
            self.log_file = self._home_log
        if clips_dir is not None:
            if journal is None:
                raise ValueError("a LabelServer with clips_dir needs the journal its answers go "
                                 "to: pass journal= (an AnswerJournal)")
            self.attach(clips_dir, journal, layout=layout,
                        practice_done_file=practice_done_file, log_file=log_file)
        else:
            self._set_layout(layout)
            self.practice_done_file = None

    def _set_layout(self, layout: str) -> None:
        if layout not in ("sequential", "side_by_side"):
            raise ValueError(f"layout must be 'sequential' or 'side_by_side', got {layout!r}.")
        self.layout = layout

    # ----------------------------------------------------------------- lifetime
    def attach(self, clips_dir: str | Path, journal: AnswerJournal, *,
               texts: StudyTexts | None = None, participant: str | None = None,
               layout: str | None = None, practice_done_file: str | Path | None = None,
               log_file: str | Path | None = None) -> None:
        """Serves a run: its clips, its journal, its practice round (replacing any other).

        Args:
            clips_dir: the run's clip folder.
            journal: the run's answer journal.
            texts: the run's instructions and advice; the current ones if None.
            participant: written into every answer line; the current one if None.
            layout: ``"sequential"`` or ``"side_by_side"``; the current one if None.
            practice_done_file: a file whose presence means the practice round is done.
            log_file: where requests are logged; ``server.log`` beside ``clips_dir`` if None.
        """
        clips_dir = Path(clips_dir).resolve()
        clips_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
        with self._lock:
            self._set_layout(layout or self.layout)
            self.clips_dir, self.journal = clips_dir, journal
            self.texts = texts or self.texts
            self.participant = participant or self.participant
            self.practice_done_file = Path(practice_done_file) if practice_done_file else None
            self.log_file = Path(log_file) if log_file else clips_dir.parent / "server.log"
            self.practice, self.preparing, self.progress = [], None, None
            self.next_session_at, self.run_done, self._session = None, False, None
            if self._next_part is not None:
                self.part, self._next_part = self._next_part, None

    def next_part(self, number: int, parts: int) -> None:
        """Says that the next run to :meth:`attach` is part ``number`` of a ``parts``-run study.

        The part changes at the attach, not here: until the next run is served, the page
        goes on saying that the last part is done and the next one is coming (setting
        :attr:`part` at once would make the finished run look like the study's last one,
        and the page would show its final screen for good).
        """
        with self._lock:
            self._next_part = (int(number), int(parts))

    def detach(self) -> None:
        """Stops serving the run (it ended); the page says the run is done. The server and
        its socket stay up for the next :meth:`attach`; requests are logged to the server's
        own ``log_file`` again."""
        with self._lock:
            if self._session is not None:
                self._session.done.set()
            self._session, self.clips_dir, self.journal = None, None, None
            self.practice, self.preparing, self.next_session_at = [], None, None
            self.run_done = True
            if self._home_log is not None:
                self.log_file = self._home_log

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

    def _answered(self, item: _Item) -> bool:
        return self.journal is not None and item.id in self.journal

    def open_session(self, number: int, items: list[tuple[int, tuple[str, str]]]) -> None:
        """Shows the queries ``items`` (query id, clip file names) to the participant.

        Queries answered already (before a restart) may be among them: the page skips them
        and counts them, so it shows each query's place in the whole session.
        """
        if self.journal is None:
            raise RuntimeError("no run is attached to this LabelServer")
        session = _Session(number, [_Item(int(i), clips) for i, clips in items])
        with self._lock:
            self.preparing, self.next_session_at = None, None
            self._session = session
            if all(self._answered(item) for item in session.items):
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
        with self._lock:
            return (self.running and self._session is session
                    and all(self._answered(item) for item in session.items))

    def end_session(self, next_session_in_s: float | None = None) -> dict[str, float | None]:
        """Back to the waiting screen (training runs until the next session).

        Args:
            next_session_in_s: a guess of the wait until the next session, shown on the page.

        Returns:
            When the session opened and when its first clip was shown (time.time()).
        """
        with self._lock:
            session, self._session = self._session, None
            self.next_session_at = (None if next_session_in_s is None
                                    else time.time() + next_session_in_s)
        if session is None:
            return {"opened": None, "first_shown": None}
        return {"opened": session.started, "first_shown": session.first_shown}

    # ----------------------------------------------------------------- requests
    def _labels(self) -> int:
        return 0 if self.journal is None else self.journal.labels

    def _study_done(self) -> bool:
        """Whether nothing more will be asked: the run is done (or its budget spent) and it
        is the last of the study (or the only run)."""
        last = self.part is None or self.part[0] >= self.part[1]
        return last and self._run_over()

    def _run_over(self) -> bool:
        """Whether the run asks nothing more: it ended, or its budget is spent."""
        return self.run_done or (self.progress is not None and self.journal is not None
                                 and self._labels() >= self.progress["budget"])

    def _phase(self) -> str:
        if self._session is not None and not all(map(self._answered, self._session.items)):
            return "labelling"
        if self._study_done():
            return "done"
        if self._run_over():
            return "between"  # this run asks nothing more; the study's next run follows
        if self._session is not None:
            return "labelling"
        return "preparing" if self.preparing is not None else "waiting"

    def _survey_json(self) -> dict[str, Any] | None:
        if self.survey is None:
            return None

        return {"submitted": self.survey.submitted, "questions": survey_questions()}

    def state(self) -> dict[str, Any]:
        with self._lock:
            session = self._session
            queries = [] if session is None else [
                item.as_json(self, self._answered(item)) for item in session.items]
            progress = None if self.progress is None else {
                **self.progress, "labels": self._labels()}
            if progress is not None:
                progress = {k: progress[k] for k in ("session", "sessions", "labels", "budget")}
            return {
                "phase": self._phase(), "env_id": self.env_id, "participant": self.participant,
                "layout": self.layout, "session": None if session is None else session.number,
                "session_started": None if session is None else session.started,
                "session_first_shown": None if session is None else session.first_shown,
                "server_time": time.time(), "queries": queries,
                "preparing": self.preparing, "progress": progress,
                "part": None if self.part is None else list(self.part),
                "next_session_at": self.next_session_at,
                "practice": [item.as_json(self) for item in self.practice],
                "practice_done": self.practice_done or not self.practice,
                "survey": self._survey_json() if self._study_done() else None,
                "instructions": list(self.texts.instructions), "advice": list(self.texts.advice),
            }

    def answer(self, body: Any) -> tuple[int, dict[str, Any]]:
        """Validates and records one answer; returns (HTTP status, JSON reply)."""
        if not isinstance(body, dict):
            return 400, {"error": "the body must be a JSON object"}
        query_id, choice = body.get("query_id"), body.get("choice")
        if type(query_id) is not int:
            return 400, {"error": "query_id must be an integer"}
        if not isinstance(choice, str) or choice not in CHOICES:
            return 400, {"error": f"choice must be one of {sorted(CHOICES)} (a string)"}
        client_time = body.get("time_taken_s")
        if client_time is not None and not is_duration(client_time):
            return 400, {"error": "time_taken_s must be a finite number >= 0"}
        with self._lock:
            session, journal = self._session, self.journal
            if (session is None or journal is None
                    or query_id not in {item.id for item in session.items}):
                return 404, {"error": f"query {query_id} is not in the current session"}
            now = time.time()
            since = now - max(session.clock_start, session.last_answer)
            # The page's clock measures from when the query was shown; it cannot exceed
            # the time since the session's first clip was shown, whatever a client claims.
            taken = (since if client_time is None
                     else min(float(client_time), now - session.clock_start))
            try:
                journal.record(query_id, choice, time_taken_s=taken,
                               server_time_s=since, session=session.number,
                               participant=self.participant)
            except AlreadyAnsweredError:
                return 409, {"error": f"query {query_id} is answered already"}
            session.last_answer = now
            remaining = sum(not self._answered(item) for item in session.items)
            labels = self._labels()
            # The last label of the budget, in the study's last run: the page says it is over.
            done = (remaining == 0 and self.progress is not None
                    and labels >= self.progress["budget"]
                    and (self.part is None or self.part[0] >= self.part[1]))
            if remaining == 0:
                session.done.set()
        return 200, {"ok": True, "remaining": remaining, "labels": labels, "done": done}

    def submit_survey(self, body: Any) -> tuple[int, dict[str, Any]]:
        """Hands a survey submission to :attr:`survey`; 404 when the study has none."""
        if self.survey is None:
            return 404, {"error": "this study has no survey"}
        return self.survey.submit(body)

    def mark_practice_done(self) -> None:
        if self.practice_done_file is not None:
            self.practice_done_file.parent.mkdir(parents=True, exist_ok=True)
            with open_private(self.practice_done_file, "w", encoding="utf-8") as handle:
                handle.write(json.dumps({"done": True}) + "\n")

    def clip_path(self, name: str) -> Path | None:
        """The clip file ``name`` inside :attr:`clips_dir`, or None.

        The first request for a clip of the open session starts the session's clock.
        """
        clips_dir = self.clips_dir
        if clips_dir is None or not _CLIP_NAME.match(name):
            return None
        path = (clips_dir / name).resolve()
        if not path.is_relative_to(clips_dir) or not path.is_file():
            return None
        with self._lock:
            session = self._session
            if (session is not None and session.first_shown is None
                    and any(name in item.clips for item in session.items)):
                session.first_shown = time.time()
        return path


class _Handler(BaseHTTPRequestHandler):
    app: LabelServer
    server_version = "sdp-label"
    sys_version = ""
    # Set by a valid X-Auth header: the reply is then signed for the page (X-Proof).
    _reply_nonce: str | None = None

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
        if self._reply_nonce is not None:
            self.send_header("X-Proof", sign(self.app.token, "res", self._reply_nonce,
                                             str(int(status)), body))
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, payload: dict[str, Any]) -> None:
        self._send(status, json.dumps(payload).encode(), "application/json")

    def _authorised(self, body: bytes = b"") -> tuple[bool, str]:
        """Whether the request carries the token or a valid signature; replies 401 / 403
        (and gives False) otherwise."""
        self._reply_nonce = None
        parts = urlsplit(self.path)
        signature = self.headers.get("X-Auth")
        if signature is not None:
            status, nonce = self.app.check_signature(signature, self.command, self.path, body)
            self._reply_nonce = nonce
            if status == 200:
                return True, parts.path
            if status == 401:  # made for a server that has stopped since: ask hello again
                self._json(401, {"error": "signed for another server; ask /api/hello again"})
                return False, parts.path
        else:
            token = self.headers.get("X-Token") or parse_qs(parts.query).get("token", [None])[0]
            if self.app.check_token(token):
                return True, parts.path
        self._json(HTTPStatus.FORBIDDEN, {"error": "missing or wrong token"})
        return False, parts.path

    def _clip_authorised(self, path: str) -> bool:
        """A clip request with the key of its clip (what the page's videos use)."""
        key = parse_qs(urlsplit(self.path).query).get("key", [None])[0]
        name = unquote(path[len("/clips/"):])
        return key is not None and hmac.compare_digest(key.encode(),
                                                       self.app.clip_key(name).encode())

    def _get_path(self) -> str | None:
        """The path of an authorised GET; None once a reply (favicon, hello, 403) is sent."""
        self._reply_nonce = None
        parts = urlsplit(self.path)
        if parts.path == "/favicon.ico":  # browsers ask without the token
            self._send(204, b"", "image/x-icon")
            return None
        if parts.path == "/api/hello":  # the server's proof: nothing secret asked or told
            self._json(*self.app.hello(parse_qs(parts.query).get("c", [""])[0]))
            return None
        if parts.path.startswith("/clips/") and "key=" in parts.query:
            if self._clip_authorised(parts.path):
                return parts.path
            self._json(HTTPStatus.FORBIDDEN, {"error": "wrong clip key"})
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
        asked = self.headers.get("Range")
        if asked is None or not asked.strip():
            self._send(200, data, "video/mp4", {"Accept-Ranges": "bytes"})
            return
        match = _RANGE.match(asked.strip())
        if not match:
            self._json(400, {"error": "Range must be bytes=FIRST-LAST (one range, at most "
                                      "15 digits a bound)"})
            return
        first, last = match.groups()
        if not (first or last):
            self._send(200, data, "video/mp4", {"Accept-Ranges": "bytes"})
            return
        # Browsers fetch video by byte ranges to seek (replay).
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

    def _read_body(self) -> bytes | None:
        """Reads a small body; on a bad length, replies 411/413 and gives None."""
        length = self.headers.get("Content-Length", "").strip()
        if not re.fullmatch(r"[0-9]+", length):
            self._json(411, {"error": "Content-Length required"})
            return None
        if len(length) > 9 or int(length) > _MAX_BODY:
            self._json(413, {"error": f"body over {_MAX_BODY} bytes"})
            return None
        return self.rfile.read(int(length))

    def _parse_json(self, raw: bytes) -> tuple[bool, Any]:
        """Decodes a JSON body; on a bad one, replies 400/415 and gives False."""
        if not self.headers.get("Content-Type", "").startswith("application/json"):
            self._json(415, {"error": "send application/json"})
            return False, None
        try:
            return True, json.loads(raw or b"null")
        except RecursionError:
            self._json(400, {"error": "the body is not JSON this server reads: nested too "
                                      "deeply"})
        except (ValueError, UnicodeDecodeError):
            self._json(400, {"error": "the body is not JSON"})
        return False, None

    def _read_json(self) -> tuple[bool, Any]:
        """Reads a small JSON body; on a bad one, replies 400/411/413/415 and gives False."""
        raw = self._read_body()
        return (False, None) if raw is None else self._parse_json(raw)

    def do_POST(self) -> None:  # noqa: N802 (stdlib's name)
        self._reply_nonce = None
        raw = self._read_body()  # before the check: a signature covers the body
        if raw is None:
            return
        ok, path = self._authorised(raw)
        if not ok:
            return
        if path not in ("/api/answer", "/api/practice_done", "/api/participant"):
            self._json(404, {"error": "not found"})
            return
        ok, body = self._parse_json(raw)
        if not ok:
            return
        if path == "/api/practice_done":
            self.app.mark_practice_done()
            self._json(200, {"ok": True})
        elif path == "/api/participant":
            self._json(*self.app.submit_survey(body))
        else:
            self._json(*self.app.answer(body))

    def _method_not_allowed(self) -> None:
        self._json(405, {"error": "method not allowed"})

    do_PUT = do_DELETE = do_PATCH = _method_not_allowed


LabelServer._handler, LabelServer._thread_name = _Handler, "sdp-label-server"
