"""The optional demographic survey a participant fills in after the study.

The paper's participants "filled out a demographic survey which included questions
pertaining to their age, race/ethnicity, education level completed, and area of
expertise" (Appendix, Human Subject Study Details), and the results are broken down by
gender, age, education (tab:AUC_demographics) and CS vs non-CS background
(tab:cs_vs_non_cs). The answers are kept apart from the labels, in
``<study_dir>/participant.json``; every question can be answered "prefer not to say".
"""

from __future__ import annotations

import json
import os
import secrets
import threading
from http.server import ThreadingHTTPServer
from pathlib import Path
from typing import Any

from sdp_torchrl.human._journal import now_iso, open_private
from sdp_torchrl.human._server import _Handler, _LocalApp
from sdp_torchrl.human._study import PARTICIPANT_FILE
from sdp_torchrl.human._survey import (
    FIELDS,
    MULTI_FIELDS,
    PREFER_NOT,
    validate_form,
)


def _options_html(name: str, options: tuple[str, ...], multiple: bool) -> str:
    kind = "checkbox" if multiple else "radio"
    items = [*options, PREFER_NOT]
    return "".join(
        f'<label><input type="{kind}" name="{name}" value="{v}"> {v.replace("_", " ")}</label><br>'
        for v in items)


def _page() -> str:
    sections = [(name, options, False) for name, options in FIELDS.items()]
    sections += [(name, options, True) for name, options in MULTI_FIELDS.items()]
    body = "".join(
        f'<fieldset><legend>{name.replace("_", " ")}{" (all that apply)" if multi else ""}'
        f"</legend>{_options_html(name, options, multi)}</fieldset>"
        for name, options, multi in sections)
    return f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<meta name="referrer" content="no-referrer"><title>About you (optional)</title>
<style>body{{font-family:system-ui,sans-serif;max-width:40rem;margin:1.5rem auto}}
fieldset{{margin:0 0 1rem}} #status{{font-weight:600}}</style></head><body>
<h1>About you (optional)</h1>
<p>Thank you for taking part. These questions are optional; each has a "prefer not to say"
answer. Your answers are stored apart from your labels, under your pseudonym only.</p>
<form id="form">{body}<button type="submit">Submit</button></form>
<p id="status" role="status" aria-live="polite"></p>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
document.getElementById("form").addEventListener("submit", async ev => {{
  ev.preventDefault();
  const data = {{}};
  for (const el of document.querySelectorAll("input:checked")) {{
    if (el.type === "checkbox") (data[el.name] = data[el.name] || []).push(el.value);
    else data[el.name] = el.value;
  }}
  const r = await fetch("/api/participant", {{method: "POST", body: JSON.stringify(data),
    headers: {{"Content-Type": "application/json", "X-Token": token}}}});
  let reply = {{}}; try {{ reply = await r.json(); }} catch (e) {{}}
  document.getElementById("status").textContent = r.status === 200 ?
    "Saved. Thank you! You may close this page." : "Not saved: " + (reply.error || r.status);
}});
</script></body></html>"""


class ParticipantForm(_LocalApp):
    """Serves the survey page and writes a valid submission to ``participant.json``.

    Token-protected like :class:`~sdp_torchrl.human.LabelServer` (403 without it). A
    submission with a missing or unknown field or value gets 400, and a second one 409:
    the first answers stand (delete the file to let the participant answer again).

    Args:
        study_dir: the participant's study folder (``participant.json`` goes there, apart
            from the runs' labels).
        participant: the pseudonym written into the record.
        host: address to bind; ``127.0.0.1`` keeps the page local to this machine.
        port: TCP port; 0 picks a free one.
        token: the secret; a fresh random one if None.

    Examples:
        >>> import tempfile
        >>> form = ParticipantForm(tempfile.mkdtemp(), "p01", port=0)
        >>> form.start().startswith("http://127.0.0.1:")
        True
        >>> form.submitted
        False
        >>> form.close()
    """

    def __init__(self, study_dir: str | os.PathLike, participant: str, *,
                 host: str = "127.0.0.1", port: int = 8765, token: str | None = None) -> None:
        self.path = Path(study_dir) / PARTICIPANT_FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.participant, self.host, self.port = participant, host, int(port)
        self.token = token or secrets.token_urlsafe(18)
        self.log_file = self.path.parent / "form.log"
        self.done = threading.Event()
        self._lock = threading.Lock()
        self._httpd: ThreadingHTTPServer | None = None
        if self.submitted:
            self.done.set()

    @property
    def submitted(self) -> bool:
        """Whether ``participant.json`` exists."""
        return self.path.exists()

    def close(self) -> None:
        """Stops the server."""
        self._shutdown()
        self.done.set()

    def submit(self, body: Any) -> tuple[int, dict[str, Any]]:
        """Validates and stores one submission; returns (HTTP status, JSON reply)."""
        try:
            answers = validate_form(body)
        except ValueError as exc:
            return 400, {"error": str(exc)}
        record = {"participant": self.participant, **answers, "submitted": now_iso()}
        with self._lock:
            if self.submitted:
                return 409, {"error": "the survey was submitted already"}
            tmp = self.path.with_name(f".{self.path.name}.tmp")
            with open_private(tmp, "w", encoding="utf-8") as handle:  # personal data: 0600
                handle.write(json.dumps(record, indent=2) + "\n")
            os.replace(tmp, self.path)
        self.done.set()
        return 200, {"ok": True}


class _FormHandler(_Handler):
    """The label server's handler (token, headers, body checks) with the survey's routes."""

    app: ParticipantForm  # type: ignore[assignment]

    def do_GET(self) -> None:  # noqa: N802 (stdlib's name)
        path = self._get_path()
        if path is None:
            return
        if path == "/":
            self._send(200, _page().encode("utf-8"), "text/html; charset=utf-8")
        else:
            self._json(404, {"error": "not found"})

    do_HEAD = do_GET

    def do_POST(self) -> None:  # noqa: N802 (stdlib's name)
        ok, path = self._authorised()
        if not ok:
            return
        if path != "/api/participant":
            self._json(404, {"error": "not found"})
            return
        ok, body = self._read_json()
        if ok:
            self._json(*self.app.submit(body))



ParticipantForm._handler, ParticipantForm._thread_name = _FormHandler, "sdp-participant-form"
