from __future__ import annotations

import json

import pytest

from sdp_torchrl.human import AlreadyAnsweredError, AnswerJournal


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
