"""``HumanTeacher``: answers and clips belong to one run, in a folder of its owner's only."""

from __future__ import annotations

import shutil
import urllib.request

import pytest
import torch

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import RunMismatchError, SessionAborted
from tests.human.conftest import Participant, make_queries


def new_run(run_dir, seed):
    """A fresh feedback store in ``run_dir`` with 2 queries; the queries, with their ids."""
    with FeedbackStore(run_dir / "feedback") as store:
        queries = make_queries(2, seed=seed)
        ids = store.add_queries(queries, env_step=100, session=1, kind="preference")
    return queries.set("query_id", torch.tensor(ids))


def test_a_new_run_never_takes_an_old_runs_answers(tmp_path, teacher_factory):
    teacher = teacher_factory(practice_pairs=0)
    person = Participant(teacher, "first")
    try:
        assert teacher.answer(new_run(tmp_path, seed=0))["label"].tolist() == [0.0, 0.0]
    finally:
        person.stop()
    teacher.close()
    # As the trainer's error advises: move the store away, start again. The human folder
    # stays, with answers to query ids 0-1, which the new run's queries reuse.
    shutil.move(tmp_path / "feedback", tmp_path / "feedback.old")
    queries = new_run(tmp_path, seed=1)
    teacher = teacher_factory(practice_pairs=0)
    with pytest.raises(RunMismatchError, match=r"answers to queries 0, 1 from run .*move .*human"):
        teacher.answer(queries)
    assert teacher.server.state()["phase"] != "labelling"  # nothing was shown


def test_a_new_run_never_shows_an_old_runs_clips(tmp_path, teacher_factory):
    teacher = teacher_factory(practice_pairs=0, timeout_s=0.5)
    with pytest.raises(SessionAborted, match="unanswered"):  # rendered, never answered
        teacher.answer(new_run(tmp_path, seed=0))
    teacher.close()
    clips = sorted(p.name for p in (tmp_path / "human" / "clips").glob("q*.mp4"))
    assert len(clips) == 4
    shutil.move(tmp_path / "feedback", tmp_path / "feedback.old")
    queries = new_run(tmp_path, seed=1)
    teacher = teacher_factory(practice_pairs=0, timeout_s=0.5)
    with pytest.raises(RunMismatchError, match=r"clips of another run \(q0_"):
        teacher.answer(queries)


def test_the_human_folder_and_its_files_are_its_owners_only(tmp_path, teacher_factory):
    teacher = teacher_factory()
    urllib.request.urlopen(teacher.start()).close()  # the page, logged
    person = Participant(teacher, "skip")
    try:
        teacher.answer(new_run(tmp_path, seed=0))
    finally:
        person.stop()
    folder = tmp_path / "human"
    assert folder.stat().st_mode & 0o777 == 0o700
    files = [p for p in folder.rglob("*") if p.is_file()]
    assert {"answers.jsonl", "sessions.jsonl", "server.log", "teacher.lock"} <= {
        p.name for p in files}
    assert any(p.suffix == ".mp4" for p in files)
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in files} == {
        p.name: "0o600" for p in files}


def test_a_restarted_teacher_keeps_the_token_of_its_open_page(tmp_path, teacher_factory):
    first = teacher_factory()
    token = first.server.token
    first.close()
    second = teacher_factory()
    assert second.server.token == token  # the open tab's link still works
    second.close()
    assert (tmp_path / "human" / "token").stat().st_mode & 0o777 == 0o600
    assert teacher_factory(token="given").server.token == "given"  # an explicit one wins


def test_the_stores_answers_of_a_human_run_are_private(tmp_path, teacher_factory):
    import os

    old = os.umask(0o022)
    try:
        teacher = teacher_factory(practice_pairs=0)
        queries = new_run(tmp_path, seed=0)  # the trainer makes the store after the teacher
        person = Participant(teacher, "first")
        try:
            answers = teacher.answer(queries)
        finally:
            person.stop()
        with FeedbackStore(tmp_path / "feedback") as store:
            store.record_batch(queries["query_id"].tolist(), answers, teacher=teacher.name,
                               time_taken_s=0.0)
    finally:
        os.umask(old)
    assert (tmp_path / "feedback").stat().st_mode & 0o777 == 0o700
    assert (tmp_path / "feedback" / "answers.jsonl").stat().st_mode & 0o777 == 0o600


def test_another_runs_answers_are_refused_at_start_not_at_the_first_session(
        tmp_path, teacher_factory):
    teacher = teacher_factory(practice_pairs=0)
    person = Participant(teacher, "first")
    try:
        teacher.answer(new_run(tmp_path, seed=0))
    finally:
        person.stop()
    teacher.close()
    # A fresh run in the same folder: no query yet (random steps and exploration to come).
    shutil.move(tmp_path / "feedback", tmp_path / "feedback.old")
    for fresh in (True, False):  # a run that has asked already is checked at start too
        if not fresh:
            new_run(tmp_path, seed=1)
        teacher = teacher_factory(practice_pairs=0)
        with pytest.raises(RunMismatchError, match="answers to queries 0, 1"):
            teacher.start()
        assert not teacher.server.running
        teacher.close()


def test_the_page_state_says_where_the_participant_is_in_the_run(tmp_path, teacher_factory):
    import time

    teacher = teacher_factory(practice_pairs=0, budget=4, per_session=2)
    with FeedbackStore(tmp_path / "feedback") as store:
        for session in (1, 2):
            ids = store.add_queries(make_queries(2, seed=session), env_step=100 * session,
                                    session=session, kind="preference")
            queries = store.pending_queries("preference")
            person = Participant(teacher, "skip" if session == 1 else "first")
            try:
                answers = teacher.answer(queries)
            finally:
                person.stop()
            store.record_batch(ids, answers, teacher=teacher.name, time_taken_s=0.0)
            if session == 1:
                state = teacher.server.state()
                assert state["progress"] == {"session": 1, "sessions": 2, "labels": 0,
                                             "budget": 4}
                time.sleep(1.0)  # the wait between sessions, measured for the next one
    state = teacher.server.state()
    # Session 1 was skipped whole: the budget needs one session more than planned.
    assert state["progress"] == {"session": 2, "sessions": 3, "labels": 2, "budget": 4}
    assert 0.5 < state["next_session_at"] - state["server_time"] < 5
