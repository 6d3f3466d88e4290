"""The labelling page in a real headless chromium: keys in, labels in the store."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sdp_torchrl.feedback import FeedbackStore
from tests.human.conftest import make_queries

ROOT = Path(__file__).resolve().parents[2]


def in_thread(key, function, *args):
    """Runs ``function(*args)`` in a daemon thread; its result (or ``"error"``) lands in the
    returned dict under ``key``."""
    result: dict = {}

    def target():
        try:
            result[key] = function(*args)
        except BaseException as exc:  # surfaced by the test
            result["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, result


def answer_in_thread(teacher, queries):
    """Runs the blocking ``teacher.answer`` the way training would, in a worker thread."""
    thread, result = in_thread("answers", teacher.answer, queries)
    deadline = time.monotonic() + 60
    while teacher.server.state()["phase"] != "labelling":
        assert thread.is_alive(), result
        assert time.monotonic() < deadline, "the session never opened"
        time.sleep(0.05)
    return thread, result


def progress(page, text):
    page.wait_for_function("t => document.getElementById('progress').textContent.startsWith(t)",
                           arg=text, timeout=15_000)


def journal_ids(folder):
    lines = (folder / "answers.jsonl").read_text().splitlines()
    return [json.loads(line)["query_id"] for line in lines if line.strip()]


def test_a_session_labelled_with_keys_lands_in_the_store(browser, store_with_queries,
                                                         teacher_factory, tmp_path):
    store, queries = store_with_queries
    teacher = teacher_factory()
    thread, result = answer_in_thread(teacher, queries)
    page = browser.new_page()
    page.goto(teacher.url)
    # The page fetches its instructions after load: wait for them (a loaded machine is slow).
    page.wait_for_function("t => document.getElementById('instructions').innerText.includes(t)",
                           arg="Pole is attached to a cart.", timeout=15_000)
    page.keyboard.press("Enter")
    # Practice round first: its answer is never journalled.
    progress(page, "Practice round")
    page.wait_for_function("document.getElementById('v0').readyState >= 2 && "
                           "document.getElementById('v0').videoWidth === 64", timeout=15_000)
    page.keyboard.press("Space")
    page.keyboard.press("ArrowLeft")
    progress(page, "Query 1 of 3")
    assert not (tmp_path / "human" / "answers.jsonl").read_text()
    # An answer before clip 2 was shown is refused; a double press counts once.
    page.keyboard.press("ArrowRight")
    page.wait_for_function("document.getElementById('status').textContent.includes('clip 2')")
    page.keyboard.press("Space")
    page.wait_for_function("document.getElementById('v1').readyState >= 2")
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    progress(page, "Query 2 of 3")
    page.keyboard.press("Space")
    page.keyboard.press("r")
    page.keyboard.press("ArrowDown")
    progress(page, "Query 3 of 3")
    page.keyboard.press("Space")
    page.keyboard.press("s")
    thread.join(30)
    assert "error" not in result, result
    answers = result["answers"]
    assert answers["label"][:2].tolist() == [0.0, 0.5]
    assert answers["mask"].tolist() == [True, True, False]
    # A replayed request from the page gets a 409 and changes nothing.
    replay = page.evaluate("""async () => (await fetch('/api/answer', {method: 'POST',
        headers: {'Content-Type': 'application/json', 'X-Token': token},
        body: JSON.stringify({query_id: 0, choice: 'second'})})).status""")
    assert replay in (404, 409)  # the session is over: 404; during it: 409
    page.close()
    store.record_batch(queries["query_id"].tolist(), answers, teacher=teacher.name,
                       time_taken_s=0.0)
    assert store.pending() == [] and store.num_labels() == 2
    assert store.training_set("preference")["label"].tolist() == [0.0, 0.5]
    assert {r["teacher"] for r in store.answers()} == {"human:p01"}
    assert all(r["time_taken_s"] > 0 for r in store.answers())
    assert journal_ids(tmp_path / "human") == [0, 1, 2]
    session = json.loads((tmp_path / "human" / "sessions.jsonl").read_text())
    assert session["asked"] == 3 and session["skipped"] == 1


def test_a_killed_server_loses_and_duplicates_nothing(browser, tmp_path, teacher_factory):
    store = FeedbackStore(tmp_path / "feedback")
    store.add_queries(make_queries(3, seed=1), env_step=500, session=1, kind="preference")
    store.close()
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("_serve_session.py")),
                             str(tmp_path)], cwd=ROOT, env=env)
    try:
        deadline = time.monotonic() + 90
        while not (tmp_path / "url.txt").exists():
            assert proc.poll() is None, "the serving process died"
            assert time.monotonic() < deadline
            time.sleep(0.1)
        page = browser.new_page()
        page.goto((tmp_path / "url.txt").read_text())
        page.keyboard.press("Enter")
        progress(page, "Practice round")
        page.keyboard.press("Space")
        page.keyboard.press("ArrowRight")
        progress(page, "Query 1 of 3")
        page.keyboard.press("Space")
        page.keyboard.press("ArrowRight")
        progress(page, "Query 2 of 3")
        page.keyboard.press("Space")
        page.keyboard.press("ArrowDown")
        progress(page, "Query 3 of 3")
        page.close()
    finally:
        proc.send_signal(signal.SIGKILL)  # a crash: no cleanup runs
        proc.wait(10)
    assert journal_ids(tmp_path / "human") == [0, 1]
    # Restart: the store still lists all 3 as pending; only query 2 is shown again.
    store = FeedbackStore(tmp_path / "feedback")
    pending = store.pending_queries("preference")
    assert pending["query_id"].tolist() == [0, 1, 2]
    teacher = teacher_factory()
    thread, result = answer_in_thread(teacher, pending)
    assert [q["id"] for q in teacher.server.state()["queries"] if not q["answered"]] == [2]
    page = browser.new_page()
    page.goto(teacher.url)
    page.keyboard.press("Enter")  # practice was done before the crash: straight to work
    progress(page, "Query 3 of 3")  # its place in the whole session, not "1 of 1"
    page.keyboard.press("Space")
    page.keyboard.press("ArrowLeft")
    thread.join(30)
    page.close()
    assert "error" not in result, result
    answers = result["answers"]
    assert answers["label"].tolist() == [1.0, 0.5, 0.0]
    store.record_batch(pending["query_id"].tolist(), answers, teacher=teacher.name,
                       time_taken_s=0.0)
    assert store.training_set("preference")["label"].tolist() == [1.0, 0.5, 0.0]
    assert journal_ids(tmp_path / "human") == [0, 1, 2]
    store.close()


@pytest.mark.parametrize("token", ["", "?token=wrong"])
def test_the_page_is_forbidden_without_the_token(browser, teacher_factory, token):
    teacher = teacher_factory()
    teacher.server.start()
    page = browser.new_page()
    response = page.goto(teacher.url.split("?")[0] + token)
    assert response.status == 403
    assert "Which clip" not in page.content()
    page.close()


def visible(page, element_id):
    page.wait_for_function("id => !document.getElementById(id).classList.contains('hidden')",
                           arg=element_id, timeout=30_000)


def status(page, text, element_id="status"):
    page.wait_for_function("([id, t]) => document.getElementById(id).textContent.includes(t)",
                           arg=[element_id, text], timeout=15_000)


def test_the_clip_2_warning_goes_once_clip_2_plays(browser, store_with_queries, teacher_factory):
    _, queries = store_with_queries
    teacher = teacher_factory(practice_pairs=0)
    thread, result = answer_in_thread(teacher, queries[:1])
    page = browser.new_page()
    page.goto(teacher.url)
    page.keyboard.press("Enter")
    progress(page, "Query 1 of 1")
    page.keyboard.press("ArrowLeft")
    status(page, "watch clip 2 first")
    page.keyboard.press("Space")
    page.wait_for_function("document.getElementById('status').textContent === ''")
    page.keyboard.press("ArrowLeft")
    thread.join(30)
    assert "error" not in result, result
    visible(page, "screen-wait")  # the done screen, not a "Query 2 of 1"
    page.close()


def test_an_open_page_outlives_its_server_and_takes_the_next_ones_session(browser, tmp_path):
    from sdp_torchrl.human import HumanTeacher
    from tests.human.conftest import ENV_ID, TINY, free_port

    config = TINY.override(port=free_port(), token="shared-token", practice_pairs=0)
    page = browser.new_page()
    for number, run in enumerate(("run_A", "run_B")):
        with FeedbackStore(tmp_path / run / "feedback") as store:
            ids = store.add_queries(make_queries(1, seed=number), env_step=100, session=1,
                                    kind="preference")
            queries = store.pending_queries("preference")
        assert ids == [0]
        teacher = HumanTeacher(tmp_path / run / "human", ENV_ID, config)
        try:
            thread, result = answer_in_thread(teacher, queries)
            if number == 0:
                page.goto(teacher.url)
                page.keyboard.press("Enter")
            # Run B: the same tab, no reload and no key, shows the new session by itself.
            visible(page, "screen-query")
            progress(page, "Query 1 of 1")
            page.keyboard.press("Space")
            page.keyboard.press("ArrowRight")
            thread.join(30)
            assert "error" not in result, result
            visible(page, "screen-wait")
        finally:
            teacher.close()
        # Between the runs nobody serves the page: it says so and keeps polling.
        status(page, "Server unreachable, retrying")
        assert not page.inner_text("#progress").startswith("Query 2")
        assert journal_ids(tmp_path / run / "human") == [0]
    page.close()


def wait_until(check, alive, what, timeout=90):
    """Polls ``check()`` until true; fails early once ``alive()`` is false."""
    deadline = time.monotonic() + timeout
    while not check():
        assert alive(), f"the run stopped before {what}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def serving(port):
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1):
            return True
    except OSError:
        return False


def label_next(page, alive, key="ArrowLeft", text="Query"):
    """Answers the next query the page shows by itself (the run decides when)."""
    wait_until(lambda: page.evaluate(
        "t => mode === 'query' && !busy && document.getElementById('progress')"
        ".textContent.startsWith(t)", text), alive, f"the page to show {text!r}")
    page.keyboard.press("Space")
    page.keyboard.press(key)


def text(page, element_id):
    return page.evaluate("id => document.getElementById(id).textContent", element_id)


def test_a_two_run_study_runs_both_arms_in_one_open_tab(browser, tmp_path):
    sys.path.insert(0, str(ROOT / "recipes"))
    try:
        import human_study
    finally:
        sys.path.remove(str(ROOT / "recipes"))
    from omegaconf import OmegaConf

    from sdp_torchrl.human import StudyPlan
    from tests.human.conftest import TINY_RUN, free_port

    port = free_port()
    cfg = OmegaConf.create({"participant": "p01", "env_id": "dmc:cartpole-swingup",
                            "seed": 0, "salt": "sdp-human-study", "form": True,
                            "study_dir": str(tmp_path / "p01"),
                            "overrides": [*TINY_RUN, f"human.port={port}"]})
    # Run B waits until the test has seen the screen between the parts: on a fast machine the
    # page's once-a-second poll could otherwise fall on either side of that moment.
    between_seen, started = threading.Event(), []

    def run_one(run_cfg, page):
        started.append(run_cfg)
        if len(started) == 2:
            between_seen.wait(60)
        return human_study.run_pebble(run_cfg, page=page)

    thread, result = in_thread("plan", human_study.run, cfg, run_one)
    alive = thread.is_alive
    wait_until(lambda: serving(port), alive, "run A's page")
    # Another program tries the port all along, between the two runs too.
    squatted, stop = [], threading.Event()

    def squat():
        while not stop.is_set():
            with socket.socket() as sock:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    sock.bind(("127.0.0.1", port))
                    squatted.append(time.monotonic())
                except OSError:
                    pass
            time.sleep(0.02)

    squatter = threading.Thread(target=squat, daemon=True)
    squatter.start()
    plan = StudyPlan.load(tmp_path / "p01" / "study.json")
    page = browser.new_page()
    page.goto(f"http://127.0.0.1:{port}/?token={plan.token}")
    page.keyboard.press("Enter")
    for _ in range(2):  # run A's practice round, while it trains
        label_next(page, alive, text="Practice round")
    for part, session, labels in ((1, 1, 0), (1, 2, 1), (2, 1, 0), (2, 2, 1)):
        label_next(page, alive, text="Query 1 of 1")
        shown = text(page, "progress")
        # Where the participant is overall: the session of the run, labels of the budget.
        assert (f"session {session} of 2" in shown and f"labels {labels} of 2" in shown
                and f"part {part} of 2" in shown), shown
        if (part, session) != (2, 2):
            wait_until(lambda: page.evaluate("mode === 'wait'"), alive,
                       f"the end of part {part}, session {session}")
            if session == 2:
                wait_until(lambda: "Part 1 of 2 is done" in text(page, "wait-text"), alive,
                           "the screen between the parts")
                between_seen.set()
    # The last query of the last run: the final screen, with the survey, for good.
    wait_until(lambda: page.evaluate("mode === 'done'"), alive, "the final screen")
    visible(page, "screen-done")
    assert "All done" in text(page, "screen-done")
    stop.set()
    squatter.join(5)
    assert squatted == [], "another program got the study's port"
    visible(page, "survey")
    for name in ("age_range", "gender", "education", "expertise", "ethnicity"):
        page.check(f"#survey input[name={name}][value=prefer_not_to_say]")
    page.click("#survey button[type=submit]")
    status(page, "Saved", "survey-status")
    thread.join(120)
    assert "error" not in result, result
    time.sleep(2.5)  # the page's polls, had it gone on, would now find no server
    assert page.evaluate("mode === 'done'") and text(page, "status") == ""
    page.close()
    survey = json.loads((tmp_path / "p01" / "participant.json").read_text())
    assert survey["gender"] == "prefer_not_to_say" and survey["ethnicity"] == ["prefer_not_to_say"]
    for name, arm in plan.runs():
        run_dir = tmp_path / "p01" / name
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["labels"] == 2 and summary["sdp"] == (arm == "sdp_pebble")
        assert journal_ids(run_dir / "human") == [0, 1]


class Squatter:
    """Another program on the page's port: records every request, answers 200 to all (or,
    ``silent``, holds every connection open and never answers)."""

    def __init__(self, port, silent=False):
        self.requests: list[bytes] = []
        self.silent, self.held = silent, []
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", port))
        self.sock.listen()
        self.sock.settimeout(0.2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self):
        body = json.dumps({"ok": True, "remaining": 0, "phase": "waiting",
                           "server_nonce": "0" * 32, "proof": "0" * 64}).encode()
        while not self._stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            if self.silent:
                self.held.append(conn)
                self.requests.append(b"")
                continue
            with conn:
                conn.settimeout(2)
                data = b""
                try:
                    while b"\r\n\r\n" not in data:
                        data += conn.recv(65536) or b"\r\n\r\n"
                    head, _, rest = data.partition(b"\r\n\r\n")
                    length = next((int(line.split(b":")[1]) for line in head.split(b"\r\n")
                                   if line.lower().startswith(b"content-length:")), 0)
                    while len(rest) < length:
                        rest += conn.recv(65536) or b" " * length
                    self.requests.append(head + b"\r\n\r\n" + rest)
                    conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Type: application/json\r\n"
                                 b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n"
                                 + body)
                except OSError:
                    pass

    def close(self):
        self._stop.set()
        self._thread.join(5)
        self.sock.close()


def test_a_program_on_the_freed_port_never_gets_the_token_nor_an_answer(
        browser, tmp_path, teacher_factory):
    from tests.human.conftest import free_port

    port = free_port()
    store = FeedbackStore(tmp_path / "feedback")
    store.add_queries(make_queries(2, seed=3), env_step=100, session=1, kind="preference")
    pending = store.pending_queries("preference")
    first = teacher_factory(port=port, token="the-secret-token", practice_pairs=0)
    thread, result = answer_in_thread(first, pending)
    page = browser.new_page()
    page.goto(first.url)
    page.keyboard.press("Enter")
    label_next(page, thread.is_alive, "ArrowLeft", "Query 1 of 2")
    progress(page, "Query 2 of 2")
    first.close()  # the run crashes; another local user takes the port at once
    thread.join(10)
    squatter = Squatter(port)
    try:
        page.keyboard.press("Space")
        page.keyboard.press("ArrowRight")  # answered while the other program holds the port
        wait_until(lambda: len(squatter.requests) >= 4, lambda: True, "the page's requests")
        status(page, "cannot prove")
    finally:
        squatter.close()
    assert squatter.requests
    for raw in squatter.requests:
        assert b"the-secret-token" not in raw, raw
    assert journal_ids(tmp_path / "human") == [0]
    # The run restarts on its port: the same tab shows the answer that never arrived again.
    second = teacher_factory(port=port, token="the-secret-token", practice_pairs=0)
    thread, result = answer_in_thread(second, pending)
    label_next(page, thread.is_alive, "ArrowDown", "Query 2 of 2")
    thread.join(30)
    assert "error" not in result, result
    assert result["answers"]["label"].tolist() == [0.0, 0.5]
    assert journal_ids(tmp_path / "human") == [0, 1]
    page.close()
    store.close()


def test_a_program_on_the_port_that_never_replies_does_not_freeze_the_page(
        browser, tmp_path, teacher_factory):
    from tests.human.conftest import free_port

    port = free_port()
    store = FeedbackStore(tmp_path / "feedback")
    store.add_queries(make_queries(1, seed=5), env_step=100, session=1, kind="preference")
    first = teacher_factory(port=port, token="tok", practice_pairs=0)
    thread, result = answer_in_thread(first, store.pending_queries("preference"))
    page = browser.new_page()
    page.goto(first.url)
    page.keyboard.press("Enter")
    label_next(page, thread.is_alive, "ArrowLeft", "Query 1 of 1")
    thread.join(30)
    store.record_batch([0], result["answers"], teacher=first.name, time_taken_s=0.0)
    first.close()  # the page polls on, waiting for session 2
    squatter = Squatter(port, silent=True)
    wait_until(lambda: squatter.requests, lambda: True, "the page's next poll")
    squatter.close()  # the port is free again, but the page's request still hangs
    try:
        store.add_queries(make_queries(1, seed=6), env_step=200, session=2, kind="preference")
        second = teacher_factory(port=port, token="tok", practice_pairs=0)
        thread, result = answer_in_thread(second, store.pending_queries("preference"))
        label_next(page, thread.is_alive, "ArrowRight", "Query 1 of 1")  # after its 10 s
        thread.join(30)
        assert "error" not in result, result
        assert result["answers"]["label"].tolist() == [1.0]
    finally:
        for conn in squatter.held:
            conn.close()
    page.close()
    store.close()


def test_side_by_side_clips_must_both_play_before_an_answer(browser, tmp_path, teacher_factory):
    store = FeedbackStore(tmp_path / "feedback")
    store.add_queries(make_queries(1, length=40, seed=4), env_step=100, session=1,
                      kind="preference")
    teacher = teacher_factory(practice_pairs=0, layout="side_by_side")
    thread, result = answer_in_thread(teacher, store.pending_queries("preference"))
    page = browser.new_page()
    page.goto(teacher.url)
    page.keyboard.press("Enter")
    progress(page, "Query 1 of 1")
    page.keyboard.press("ArrowLeft")  # the 1.6 s clips have not played yet
    status(page, "both clips")
    assert journal_ids(tmp_path / "human") == []
    page.wait_for_function("document.getElementById('v0').ended && "
                           "document.getElementById('v1').ended", timeout=15_000)
    page.keyboard.press("ArrowLeft")
    thread.join(30)
    assert "error" not in result, result
    assert result["answers"]["label"].tolist() == [0.0]
    page.close()
    store.close()


def test_a_kill_in_the_first_session_then_a_restart_loses_and_repeats_nothing(browser, tmp_path):
    from tests.human.conftest import TINY_RUN, free_port

    port = free_port()
    command = [sys.executable, str(ROOT / "recipes" / "pebble.py"), "--config-name", "human",
               *TINY_RUN, "fb.queries.per_session=2", "fb.queries.budget=4", f"run_dir={tmp_path}",
               f"human.port={port}", "human.token=tok", "human.practice_pairs=0"]
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    try:
        alive = lambda: proc.poll() is None  # noqa: E731
        wait_until(lambda: serving(port), alive, "the page")
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{port}/?token=tok")
        page.keyboard.press("Enter")
        label_next(page, alive, "ArrowLeft", "Query 1 of 2")
        progress(page, "Query 2 of 2")
        assert journal_ids(tmp_path / "human") == [0]
        crashed_session = page.evaluate("queueFrom")
    finally:
        proc.send_signal(signal.SIGKILL)  # a crash in the first session: no cleanup runs
        proc.wait(10)
    status(page, "Server unreachable")
    proc = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    try:
        alive = lambda: proc.poll() is None  # noqa: E731
        # The same tab picks up the restarted run: only query 1 is asked again, shown at
        # its place in the session (the crashed run's screen said "Query 2 of 2" too, so
        # wait for the restarted run's session first).
        wait_until(lambda: page.evaluate("t => queueFrom !== null && queueFrom !== t",
                                         crashed_session), alive, "the restarted session")
        label_next(page, alive, "ArrowRight", "Query 2 of 2")
        label_next(page, alive, "ArrowDown", "Query 1 of 2")  # session 2
        label_next(page, alive, "ArrowDown", "Query 2 of 2")
        # The budget's last label: a single run's page says it is over, for good.
        wait_until(lambda: page.evaluate("mode === 'done'"), lambda: True, "the final screen")
        assert "All done" in text(page, "screen-done")
        assert proc.wait(120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    page.close()
    assert journal_ids(tmp_path / "human") == [0, 1, 2, 3]
    with FeedbackStore(tmp_path / "feedback") as store:
        answers = store.answers()
        assert [r["query_id"] for r in answers] == [0, 1, 2, 3]
        assert [r["label"] for r in answers] == [0.0, 1.0, 0.5, 0.5]
    assert json.loads((tmp_path / "summary.json").read_text())["labels"] == 4
