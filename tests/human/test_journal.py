from __future__ import annotations

import json

import pytest

from sdp_torchrl.human import AlreadyAnsweredError, AnswerJournal, RunMismatchError


def test_answers_survive_reopening_and_are_recorded_once(tmp_path):
    path = tmp_path / "answers.jsonl"
    journal = AnswerJournal(path)
    assert journal.record(4, "first", time_taken_s=1.0)["label"] == 0.0
    assert journal.record(7, "skip", time_taken_s=2.0)["skipped"] is True
    with pytest.raises(AlreadyAnsweredError):
        journal.record(4, "second", time_taken_s=0.1)
    journal.close()
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert [(r["query_id"], r["label"], r["skipped"]) for r in lines] == [
        (4, 0.0, False), (7, None, True)]
    reopened = AnswerJournal(path)
    assert 4 in reopened and 7 in reopened and len(reopened) == 2
    with pytest.raises(AlreadyAnsweredError):
        reopened.record(7, "equal", time_taken_s=0.1)
    assert reopened.record(8, "equal", time_taken_s=0.1)["label"] == 0.5


def test_a_truncated_last_line_is_dropped_and_cut(tmp_path):
    path = tmp_path / "answers.jsonl"
    journal = AnswerJournal(path)
    journal.record(0, "second", time_taken_s=1.0)
    journal.close()
    with open(path, "ab") as handle:
        handle.write(b'{"query_id": 1, "cho')  # a crash in the middle of a write
    with pytest.warns(UserWarning, match="truncated"):
        reopened = AnswerJournal(path)
    assert 0 in reopened and 1 not in reopened
    reopened.record(1, "first", time_taken_s=1.0)
    reopened.close()
    assert [json.loads(line)["query_id"] for line in path.read_text().splitlines()] == [0, 1]


def test_a_corrupt_middle_line_names_file_and_line(tmp_path):
    path = tmp_path / "answers.jsonl"
    path.write_text('{"query_id": 0, "label": 1.0, "skipped": false}\nnot json\n')
    with pytest.raises(ValueError, match="line 2"):
        AnswerJournal(path)


@pytest.mark.parametrize("choice, time_taken", [("left", 1.0), ("first", -1.0),
                                                ("first", float("nan"))])
def test_invalid_answers_are_refused(tmp_path, choice, time_taken):
    journal = AnswerJournal(tmp_path / "a.jsonl")
    with pytest.raises(ValueError):
        journal.record(0, choice, time_taken_s=time_taken)
    assert len(journal) == 0


def test_a_last_line_that_lost_only_its_newline_is_kept_and_ended(tmp_path):
    path = tmp_path / "answers.jsonl"
    journal = AnswerJournal(path)
    journal.record(0, "second", time_taken_s=1.0)
    journal.close()
    path.write_bytes(path.read_bytes().rstrip(b"\n"))  # a crash after the line, before "\n"
    reopened = AnswerJournal(path)
    assert 0 in reopened
    reopened.record(1, "first", time_taken_s=1.0)
    reopened.close()
    # The next answer has a line of its own, and the journal reopens with both.
    assert [json.loads(line)["query_id"] for line in path.read_text().splitlines()] == [0, 1]
    assert len(AnswerJournal(path)) == 2


def test_lines_carry_the_run_and_another_runs_answers_are_refused(tmp_path):
    path = tmp_path / "human" / "answers.jsonl"
    journal = AnswerJournal(path, run_id="a" * 64)
    journal.record(0, "first", time_taken_s=1.0)
    journal.close()
    assert json.loads(path.read_text())["run_id"] == "a" * 64
    AnswerJournal(path, run_id="a" * 64).close()  # the same run resumes
    with pytest.raises(RunMismatchError, match=r"queries 0 from run aaaaaaaaaaaa.*move .*human"):
        AnswerJournal(path, run_id="b" * 64)
    unstamped = tmp_path / "old.jsonl"
    old = AnswerJournal(unstamped)
    old.record(3, "first", time_taken_s=1.0)
    with pytest.raises(RunMismatchError, match="before answers carried their run id"):
        old.bind_run("b" * 64)
    old.close()


def test_a_huge_integer_time_is_refused_not_overflowed(tmp_path):
    journal = AnswerJournal(tmp_path / "a.jsonl")
    with pytest.raises(ValueError, match="time_taken_s must be finite"):
        journal.record(0, "first", time_taken_s=10**400)
    assert len(journal) == 0


def test_the_journal_is_readable_by_its_owner_only(tmp_path):
    path = tmp_path / "answers.jsonl"
    AnswerJournal(path).close()
    assert path.stat().st_mode & 0o777 == 0o600
