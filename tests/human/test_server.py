"""The web app's HTTP contract, with plain requests (no browser)."""

from __future__ import annotations

import http.client
import json
import socket
import time
from urllib.parse import urlsplit

import pytest

from sdp_torchrl.human import AnswerJournal, LabelServer, study_texts


@pytest.fixture
def server(tmp_path):
    clips = tmp_path / "run" / "clips"
    clips.mkdir(parents=True)
    (clips / "q0_0.mp4").write_bytes(b"0123456789")
    (tmp_path / "run" / "secret.txt").write_text("not a clip")
    journal = AnswerJournal(tmp_path / "run" / "answers.jsonl")
    app = LabelServer(clips, journal, study_texts("dmc:cartpole-swingup"),
                      "dmc:cartpole-swingup", port=0, token="tok")
    app.start()
    app.open_session(1, [(0, ("q0_0.mp4", "q0_1.mp4")), (1, ("q1_0.mp4", "q1_1.mp4"))])
    yield app
    app.close()
    journal.close()


def request(app, method, path, body=None, headers=None):
    conn = http.client.HTTPConnection(urlsplit(app.url).hostname, app.port, timeout=5)
    conn.request(method, path, body=body, headers=headers or {})
    response = conn.getresponse()
    data = response.read()
    conn.close()
    return response.status, data, response


def post(app, body, token="tok", content_type="application/json"):
    raw = body if isinstance(body, bytes) else json.dumps(body).encode()
    return request(app, "POST", f"/api/answer?token={token}", raw,
                   {"Content-Type": content_type, "Content-Length": str(len(raw))})[0]


def test_binds_localhost_and_every_route_needs_the_token(server):
    assert urlsplit(server.url).hostname == "127.0.0.1"
    for path in ("/", "/api/state", "/clips/q0_0.mp4"):
        assert request(server, "GET", path)[0] == 403
        assert request(server, "GET", path + "?token=wrong")[0] == 403
        assert request(server, "GET", path + "?token=tok")[0] == 200
    assert request(server, "GET", "/api/state", headers={"X-Token": "tok"})[0] == 200
    assert post(server, {"query_id": 0, "choice": "first"}, token="wrong") == 403
    assert len(server.journal) == 0


def test_state_lists_the_session_and_the_texts(server):
    state = json.loads(request(server, "GET", "/api/state?token=tok")[1])
    assert state["phase"] == "labelling" and state["session"] == 1
    assert [q["id"] for q in state["queries"]] == [0, 1]
    # Clip URLs carry a key of their clip, never the token (a video request goes wherever
    # the port leads); a key opens its clip only.
    clip = state["queries"][0]["clips"][0]
    assert clip == f"/clips/q0_0.mp4?key={sign('tok', 'clip', 'q0_0.mp4')}" and "tok" not in clip
    assert request(server, "GET", clip)[0] == 200
    assert request(server, "GET", clip.replace("q0_0", "q1_0"))[0] == 403
    assert state["advice"][0].startswith("The first priority")


@pytest.mark.parametrize("name", ["../secret.txt", "..%2fsecret.txt", "%2e%2e/secret.txt",
                                  "q9_0.mp4", "q0_0.mp4/..", "/etc/passwd", "secret.txt"])
def test_clip_paths_cannot_leave_the_clip_folder(server, name):
    status, data, _ = request(server, "GET", f"/clips/{name}?token=tok")
    assert status == 404 and b"not a clip" not in data


def test_clips_support_byte_ranges(server):
    status, data, response = request(server, "GET", "/clips/q0_0.mp4?token=tok",
                                     headers={"Range": "bytes=2-5"})
    assert status == 206 and data == b"2345"
    assert response.getheader("Content-Range") == "bytes 2-5/10"
    assert request(server, "GET", "/clips/q0_0.mp4?token=tok",
                   headers={"Range": "bytes=50-"})[0] == 416


@pytest.mark.parametrize("body, status", [
    ({"query_id": 0, "choice": "left"}, 400),
    ({"query_id": "0", "choice": "first"}, 400),
    ({"query_id": True, "choice": "first"}, 400),
    ({"query_id": 0, "choice": "first", "time_taken_s": -3}, 400),
    ([0, "first"], 400),
    (b"{not json", 400),
    ({"query_id": 2, "choice": "first"}, 404),   # not in the session
    ({"query_id": -1, "choice": "first"}, 404),
])
def test_malformed_or_out_of_range_answers_are_refused(server, body, status):
    assert post(server, body) == status
    assert len(server.journal) == 0


def test_wrong_content_type_size_and_length(server):
    assert post(server, {"query_id": 0, "choice": "first"}, content_type="text/plain") == 415
    big = json.dumps({"query_id": 0, "choice": "first", "pad": "x" * 5000}).encode()
    assert post(server, big) == 413
    status = request(server, "POST", "/api/answer?token=tok", None,
                     {"Content-Type": "application/json", "Content-Length": "abc"})[0]
    assert status == 411
    assert request(server, "DELETE", "/api/answer?token=tok")[0] == 405
    assert len(server.journal) == 0


def test_a_replayed_answer_is_refused_and_the_session_ends_when_all_are_in(server):
    assert post(server, {"query_id": 1, "choice": "equal", "time_taken_s": 2.0}) == 200
    assert post(server, {"query_id": 1, "choice": "first"}) == 409
    assert server.journal.get(1)["label"] == 0.5 and server.journal.get(1)["session"] == 1
    assert not server.wait(timeout=0.1)
    assert post(server, {"query_id": 0, "choice": "skip"}) == 200
    assert server.wait(timeout=1)
    assert len(server.journal) == 2


def test_a_huge_integer_time_gets_400_and_no_traceback(server, capfd):
    raw = b'{"query_id": 0, "choice": "first", "time_taken_s": ' + b"9" * 400 + b"}"
    assert post(server, raw) == 400
    assert len(server.journal) == 0
    assert "Traceback" not in capfd.readouterr().err


def test_the_log_holds_paths_but_never_the_token_and_is_private(server):
    request(server, "GET", "/api/state?token=tok")
    request(server, "GET", "/api/state?token=wrong")
    post(server, {"query_id": 0, "choice": "first"})
    # A malformed request line, which the stdlib logs whole.
    with socket.create_connection((server.host, server.port), timeout=5) as sock:
        sock.sendall(b"GET /?token=tok HTTP/9\r\n\r\n")
        sock.recv(1024)
    log = server.log_file.read_text()
    assert '"GET /api/state" 200' in log and '"POST /api/answer" 200' in log
    assert "tok" not in log.replace("<token>", "") and "wrong" not in log
    assert server.log_file.stat().st_mode & 0o777 == 0o600


def test_a_request_that_never_sends_its_body_times_out(tmp_path, capfd):
    journal = AnswerJournal(tmp_path / "answers.jsonl")
    app = LabelServer(tmp_path / "clips", journal, study_texts("dmc:cartpole-swingup"),
                      "dmc:cartpole-swingup", port=0, token="tok")
    app.request_timeout_s = 0.5
    app.start()
    try:
        with socket.create_connection((app.host, app.port), timeout=10) as sock:
            sock.sendall(b"POST /api/answer?token=tok HTTP/1.1\r\nContent-Type: "
                         b"application/json\r\nContent-Length: 50\r\n\r\n{")
            started = time.monotonic()
            assert sock.recv(1024) == b""  # the server hung up on it
            assert time.monotonic() - started < 5
    finally:
        app.close()
        journal.close()
    assert "timed out" in app.log_file.read_text()
    assert capfd.readouterr().err == ""


def test_errors_in_a_handler_go_to_the_log_not_the_console(server, capfd, monkeypatch):
    def broken():
        raise BrokenPipeError("the client hung up")

    monkeypatch.setattr(server, "state", broken)
    with pytest.raises(http.client.RemoteDisconnected):
        request(server, "GET", "/api/state?token=tok")
    for _ in range(50):  # the handler thread logs after the connection drops
        if "BrokenPipeError" in server.log_file.read_text():
            break
        time.sleep(0.05)
    assert "Traceback" in server.log_file.read_text()
    assert "BrokenPipeError" in server.log_file.read_text()
    assert "Traceback" not in capfd.readouterr().err


def raw_request(app, data: bytes) -> bytes:
    """Sends ``data`` as is and returns the whole reply (b"" if the server hung up)."""
    with socket.create_connection((app.host, app.port), timeout=5) as sock:
        sock.sendall(data)
        chunks = []
        while chunk := sock.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


@pytest.mark.parametrize("raw, field", [
    (b'{"query_id": 0, "choice": ["first"]}', b"choice"),
    (b'{"query_id": 0, "choice": {"a": 1}}', b"choice"),
    (b'{"query_id": ' + b"[" * 2000 + b"]" * 2000 + b', "choice": "first"}', b"nested"),
])
def test_malformed_answers_get_a_400_that_names_the_problem(server, raw, field):
    reply = raw_request(server, b"POST /api/answer?token=tok HTTP/1.1\r\nContent-Type: "
                        b"application/json\r\nContent-Length: " + str(len(raw)).encode()
                        + b"\r\n\r\n" + raw)
    assert reply.startswith(b"HTTP/1.0 400") and field in reply.split(b"\r\n\r\n", 1)[1]
    assert len(server.journal) == 0


def test_huge_numbers_in_headers_get_a_reply_naming_the_header(server):
    reply = raw_request(server, b"GET /clips/q0_0.mp4?token=tok HTTP/1.1\r\nRange: bytes="
                        + b"9" * 5000 + b"-\r\n\r\n")
    assert reply.startswith(b"HTTP/1.0 400") and b"Range" in reply
    reply = raw_request(server, b"POST /api/answer?token=tok HTTP/1.1\r\nContent-Type: "
                        b"application/json\r\nContent-Length: " + b"9" * 5000 + b"\r\n\r\n{}")
    assert reply.startswith(b"HTTP/1.0 413") and b"body over" in reply
    assert len(server.journal) == 0


def sign(token, *parts):
    import hashlib
    import hmac

    return hmac.new(token.encode(), "\n".join(parts).encode(), hashlib.sha256).hexdigest()


def test_the_server_proves_it_holds_the_token_and_signed_requests_need_no_token(server):
    status, data, _ = request(server, "GET", "/api/hello?c=00ff")
    hello = json.loads(data)
    assert status == 200 and hello["proof"] == sign("tok", "srv", "00ff", hello["server_nonce"])
    assert "tok" not in data.decode()
    nonce = hello["server_nonce"]
    body = json.dumps({"query_id": 0, "choice": "second"})
    auth = f"{nonce}.00c1.{sign('tok', 'req', nonce, 'POST', '/api/answer', '00c1', body)}"
    status, data, response = request(server, "POST", "/api/answer", body.encode(), {
        "X-Auth": auth, "Content-Type": "application/json"})
    assert status == 200 and server.journal.get(0)["choice"] == "second"
    # The reply is signed too: a page can tell the study's server from another program.
    assert response.getheader("X-Proof") == sign("tok", "res", "00c1", "200", data.decode())
    # A forged or stale signature is refused and records nothing.
    forged = f"{nonce}.00c2.{sign('other', 'req', nonce, 'POST', '/api/answer', '00c2', body)}"
    assert request(server, "POST", "/api/answer", body.encode(), {
        "X-Auth": forged, "Content-Type": "application/json"})[0] == 403
    stale = f"0000.00c3.{sign('tok', 'req', '0000', 'GET', '/api/state', '00c3', '')}"
    assert request(server, "GET", "/api/state", headers={"X-Auth": stale})[0] == 401
    assert len(server.journal) == 1


def test_a_session_is_timed_from_its_first_clip_shown(server):
    time.sleep(1.0)  # the session is open, nobody is there yet
    assert request(server, "GET", "/clips/q0_0.mp4?token=tok")[0] == 200
    assert post(server, {"query_id": 0, "choice": "first"}) == 200
    assert server.journal.get(0)["server_time_s"] < 0.5
    assert server.journal.get(0)["time_taken_s"] < 0.5


@pytest.mark.parametrize("host", ["0.0.0.0", ""])
def test_a_wildcard_host_warns_and_prints_a_usable_url(tmp_path, host):
    journal = AnswerJournal(tmp_path / "answers.jsonl")
    app = LabelServer(tmp_path / "clips", journal, study_texts("dmc:cartpole-swingup"),
                      "dmc:cartpole-swingup", host=host, port=0, token="tok")
    try:
        with pytest.warns(UserWarning, match="open to the network.*token is its only guard"):
            url = app.start()
        assert urlsplit(url).hostname == "127.0.0.1"
        assert request(app, "GET", "/api/state?token=tok")[0] == 200
    finally:
        app.close()
        journal.close()


def test_between_a_studys_runs_the_page_says_the_next_part_is_coming_not_done(tmp_path):
    """A two-run study: from the first run's last label until the second run is served, the
    phase is ``between`` with the first part's number; only the last run's end is ``done``."""
    def served(name):
        clips = tmp_path / name / "clips"
        clips.mkdir(parents=True)
        return clips, AnswerJournal(tmp_path / name / "answers.jsonl")

    def state():
        return json.loads(request(app, "GET", "/api/state?token=tok")[1])

    app = LabelServer(None, None, study_texts("dmc:cartpole-swingup"), "dmc:cartpole-swingup",
                      port=0, token="tok", log_file=tmp_path / "server.log")
    app.start()
    try:
        journals = []
        for part in (1, 2):
            app.next_part(part, 2)
            if part == 2:  # the first run is over and the second not yet served
                assert state()["phase"] == "between" and state()["part"] == [1, 2], state()
            clips, journal = served(f"run{part}")
            journals.append(journal)
            app.attach(clips, journal)
            assert state()["part"] == [part, 2] and state()["phase"] == "waiting"
            app.progress = {"session": 1, "sessions": 1, "budget": 1}
            app.open_session(1, [(0, ("q0_0.mp4", "q0_1.mp4"))])
            assert post(app, {"query_id": 0, "choice": "first", "time_taken_s": 1.0}) == 200
            app.detach()
            assert state()["phase"] == ("between" if part == 1 else "done"), (part, state())
            assert state()["part"] == [part, 2]
    finally:
        app.close()
        for journal in journals:
            journal.close()
