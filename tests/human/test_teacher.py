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
