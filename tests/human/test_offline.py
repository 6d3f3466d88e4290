"""Offline labelling: export -> label (scripted) -> import lands in the run's journal."""

from __future__ import annotations

import io
import json

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import (
    AnswerJournal,
    FolderInUseError,
    OfflineLabelError,
    export_queries,
    import_labels,
    label_folder,
    read_manifest,
    run_fingerprint,
)
from sdp_torchrl.human.offline import main
from tests.human.conftest import ENV_ID, make_queries


@pytest.fixture
def exported(store_with_queries, tmp_path):
    """The 3 queries of ``store_with_queries`` (run_dir = tmp_path) exported to ``out``."""
    (tmp_path / "config.yaml").write_text(f"env_id: {ENV_ID}\nsdp: true\n"
                                          "human:\n  participant: p01\n")
    export_queries(tmp_path, tmp_path / "out", clip_size=64)
    return tmp_path, tmp_path / "out"


def label(folder, answers):
    out = io.StringIO()
    count = label_folder(folder, stdin=io.StringIO(answers), stdout=out)
    return count, out.getvalue()


def journal_lines(run_dir):
    path = run_dir / "human" / "answers.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_export_writes_clips_and_a_manifest_that_names_no_method(exported):
    run_dir, folder = exported
    manifest = read_manifest(folder)
    assert [q["query_id"] for q in manifest["queries"]] == [0, 1, 2]
    assert manifest["env_id"] == ENV_ID and manifest["participant"] == "p01"
    assert all((folder / clip).stat().st_size > 0 for q in manifest["queries"]
               for clip in q["clips"])
    text = (folder / "manifest.json").read_text().lower()
    assert "sdp" not in text and "pebble" not in text and str(run_dir).lower() not in text
    with pytest.raises(FileExistsError):
        export_queries(run_dir, folder, clip_size=64)


def test_round_trip_lands_in_the_journal_and_the_resumed_teacher_uses_it(
        exported, store_with_queries, teacher_factory, tmp_path):
    run_dir, folder = exported
    store, queries = store_with_queries
    count, shown = label(folder, "2\nbogus\ne\ns\n")
    assert count == 3 and "'bogus' is not an answer" in shown and "Pole is attached" in shown
    labels = [json.loads(line) for line in (folder / "labels.jsonl").read_text().splitlines()]
    assert [(r["query_id"], r["choice"], r["label"]) for r in labels] == [
        (0, "second", 1.0), (1, "equal", 0.5), (2, "skip", None)]
    assert import_labels(folder, run_dir) == 3
    assert [(r["query_id"], r["choice"], r["source"]) for r in journal_lines(run_dir)] == [
        (0, "second", "offline"), (1, "equal", "offline"), (2, "skip", "offline")]
    # The resume: the teacher opens no session and answers from the journal.
    teacher = teacher_factory(practice_pairs=0)
    pending = store.pending_queries("preference")
    answers = teacher.answer(pending)
    assert teacher.last_session["asked"] == 0
    assert answers["label"].tolist() == [1.0, 0.5, 0.0]
    assert answers["mask"].tolist() == [True, True, False]
    store.record_batch(pending["query_id"].tolist(), answers, teacher=teacher.name,
                       time_taken_s=0.0)
    assert store.pending() == [] and store.training_set("preference")["label"].tolist() == [
        1.0, 0.5]


def test_labelling_stops_and_resumes_and_the_cli_takes_an_answer_file(exported, capsys):
    run_dir, folder = exported
    assert label(folder, "1\nq\n")[0] == 1
    answers = run_dir / "answers.txt"
    answers.write_text("2\n1\n")
    assert main(["label", str(folder), "--answers", str(answers)]) == 0
    assert "3 of 3 queries labelled" in capsys.readouterr().out
    assert main(["import", str(folder), str(run_dir)]) == 0
    assert [r["choice"] for r in journal_lines(run_dir)] == ["first", "second", "first"]
    # A second import of the same labels is refused, and changes nothing.
    assert main(["import", str(folder), str(run_dir)]) == 2
    assert "has an answer in" in capsys.readouterr().err
    assert len(journal_lines(run_dir)) == 3


def test_a_manifest_from_another_run_is_refused(exported, tmp_path):
    _, folder = exported
    label(folder, "1\n1\n1\n")
    other = tmp_path / "other_run"
    with FeedbackStore(other / "feedback") as store:
        store.add_queries(make_queries(3, seed=5), env_step=1000, session=1, kind="preference")
    with pytest.raises(OfflineLabelError, match="another run"):
        import_labels(folder, other)
    assert journal_lines(other) == []


@pytest.mark.parametrize("line, message", [
    ({"query_id": 99, "choice": "first", "label": 0.0, "time_taken_s": 1.0},
     "query 99 is not in this export"),
    ({"query_id": 0, "choice": "second", "label": 1.0, "time_taken_s": 1.0},
     "query 0 is labelled twice"),
    ({"query_id": 2, "choice": "first", "label": 1.0, "time_taken_s": 1.0}, "contradicts"),
    ({"query_id": 2, "choice": "left", "label": 0.0, "time_taken_s": 1.0}, "choice one of"),
    ({"query_id": 2, "choice": "first", "label": 0.0, "time_taken_s": -1}, "time_taken_s"),
])
def test_bad_labels_refuse_the_whole_import(exported, line, message):
    run_dir, folder = exported
    label(folder, "1\n1\n")
    with open(folder / "labels.jsonl", "a") as handle:
        handle.write(json.dumps(line) + "\n")
    with pytest.raises(OfflineLabelError, match=message):
        import_labels(folder, run_dir)
    assert journal_lines(run_dir) == []  # all or nothing


def test_labels_for_queries_answered_meanwhile_are_refused(exported, store_with_queries):
    run_dir, folder = exported
    store, _ = store_with_queries
    label(folder, "1\n1\n1\n")
    store.record(1, {"label": 0.0}, teacher="human:p01", time_taken_s=1.0)
    with pytest.raises(OfflineLabelError, match="query 1 is answered in the run's feedback"):
        import_labels(folder, run_dir)
    journal = AnswerJournal(run_dir / "human" / "answers.jsonl", run_id=run_fingerprint(run_dir))
    journal.record(2, "equal", time_taken_s=1.0)  # given in the browser before a crash
    journal.close()
    with pytest.raises(OfflineLabelError, match="query 2 has an answer"):
        import_labels(folder, run_dir)


def test_a_live_run_corrupt_or_missing_files_are_refused(exported, teacher_factory):
    run_dir, folder = exported
    with pytest.raises(FileNotFoundError, match="label the folder first"):
        import_labels(folder, run_dir)
    label(folder, "1\n")
    teacher = teacher_factory()  # the run is waiting on its page
    with pytest.raises(FolderInUseError, match="Stop that run"):
        import_labels(folder, run_dir)
    teacher.close()
    (folder / "manifest.json").write_text('{"format": "offline_label_queries", "ver')
    with pytest.raises(OfflineLabelError, match="corrupt"):
        import_labels(folder, run_dir)
    (folder / "manifest.json").unlink()
    with pytest.raises(FileNotFoundError, match="not a finished export"):
        import_labels(folder, run_dir)
    assert journal_lines(run_dir) == []


def test_export_refuses_runs_without_pending_queries(store_with_queries, tmp_path):
    store, queries = store_with_queries
    store.record_batch(queries["query_id"].tolist(),
                       TensorDict(label=torch.ones(3), mask=torch.ones(3, dtype=torch.bool),
                                  batch_size=[3]),
                       teacher="human:p01", time_taken_s=0.0)
    with pytest.raises(OfflineLabelError, match="no unanswered queries"):
        export_queries(tmp_path, tmp_path / "out", env_id=ENV_ID, clip_size=64)
    with pytest.raises(FileNotFoundError, match="no feedback queries"):
        export_queries(tmp_path / "nowhere", tmp_path / "out2", env_id=ENV_ID)


def test_labels_that_are_not_utf8_are_refused_naming_the_file(exported, capsys):
    run_dir, folder = exported
    label(folder, "1\n")
    with open(folder / "labels.jsonl", "ab") as handle:
        handle.write(b'{"query_id": 1, "choice": "first\xff", "time_taken_s": 1.0}\n')
    assert main(["import", str(folder), str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert str(folder / "labels.jsonl") in err and "line 2: not UTF-8" in err
    assert journal_lines(run_dir) == []


def test_a_huge_integer_time_is_a_problem_of_the_file_not_a_traceback(exported, capsys):
    run_dir, folder = exported
    label(folder, "1\n")
    with open(folder / "labels.jsonl", "a") as handle:
        handle.write('{"query_id": 1, "choice": "first", "label": 0.0, "time_taken_s": '
                     + "9" * 400 + "}\n")
    assert main(["import", str(folder), str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert "line 2: time_taken_s must be a finite number" in err and "Traceback" not in err
    assert journal_lines(run_dir) == []


def test_labels_and_imports_carry_the_run_and_another_runs_journal_is_refused(exported):
    run_dir, folder = exported
    label(folder, "1\n2\n")
    run_id = read_manifest(folder)["run_id"]
    assert {json.loads(line)["run_id"] for line in
            (folder / "labels.jsonl").read_text().splitlines()} == {run_id}
    assert import_labels(folder, run_dir) == 2
    assert {r["run_id"] for r in journal_lines(run_dir)} == {run_id}
    # The run's human folder answered another run's queries: export and import refuse it.
    with open(run_dir / "human" / "answers.jsonl", "a") as handle:
        handle.write(json.dumps({"query_id": 2, "choice": "first", "label": 0.0,
                                 "skipped": False, "time_taken_s": 1.0,
                                 "run_id": "f" * 64}) + "\n")
    with pytest.raises(OfflineLabelError, match="from run ffffffffffff"):
        export_queries(run_dir, run_dir / "again", clip_size=64)
    label(folder, "1\n")
    with pytest.raises(OfflineLabelError, match="from run ffffffffffff"):
        import_labels(folder, run_dir)


@pytest.mark.parametrize("raw, problem", [
    ('{"query_id": 1, "choice": ["first"], "time_taken_s": 1.0}',
     "line 2: query_id must be an integer and choice one of"),
    ('{"query_id": 1, "choice": "first", "time_taken_s": ' + "[" * 2000 + "]" * 2000 + "}",
     "line 2: not a label (nested too deeply)"),
    ('{"query_id": 1, "choice": "first", "time_taken_s": 1.0, "participant": '
     + "[" * 900 + "]" * 900 + "}", "line 2: participant must be a string"),
    ('["query_id", 1]', "line 2: not a label (a JSON list, not an object)"),
    ('{"query_id": 1, "choice": "first"}', "line 2: not a label (no time_taken_s)"),
])
def test_malformed_labels_are_reported_by_line_not_as_a_traceback(exported, capsys, raw,
                                                                  problem):
    run_dir, folder = exported
    label(folder, "1\n")
    with open(folder / "labels.jsonl", "a") as handle:
        handle.write(raw + "\n")
    assert main(["import", str(folder), str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert problem in err and "Traceback" not in err
    assert journal_lines(run_dir) == []
