"""The labelling page in a real headless chromium: keys in, labels in the store."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sdp_torchrl.feedback import FeedbackStore
from tests.human.conftest import make_queries

ROOT = Path(__file__).resolve().parents[2]


def answer_in_thread(teacher, queries):
    """Runs the blocking ``teacher.answer`` the way training would, in a worker thread."""
    result: dict = {}

    def target():
        try:
            result["answers"] = teacher.answer(queries)
        except BaseException as exc:  # surfaced by the test
            result["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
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
    assert "Pole is attached to a cart." in page.inner_text("#instructions")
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
    assert [q["id"] for q in teacher.server.state()["queries"]] == [2]
    page = browser.new_page()
    page.goto(teacher.url)
    page.keyboard.press("Enter")  # practice was done before the crash: straight to work
    progress(page, "Query 1 of 1")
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
