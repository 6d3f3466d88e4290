"""FeedbackStore: queries persisted before answers, answers fsynced one line each, resume."""

from __future__ import annotations

import json
import os
import threading

import pytest
import torch
from tensordict import TensorDict
from torch.testing import assert_close

from sdp_torchrl.feedback._store import (
    DuplicateAnswerError,
    FeedbackStore,
    FeedbackStoreCorruptError,
)

T = 4


def segment(b, offset):
    obs = torch.arange(b * T * 3, dtype=torch.float32).reshape(b, T, 3) + offset
    return TensorDict({
        "observation": obs,
        "action": -obs[..., :2],
        "reward": obs[..., :1] * 0.1,
        "index": torch.arange(b * T).reshape(b, T) + offset,
    }, batch_size=[b, T])


def pairs(b, offset=0.0):
    return TensorDict({"segment_0": segment(b, offset), "segment_1": segment(b, offset + 1000)},
                      batch_size=[b])


def singles(b, offset=0.0):
    return TensorDict({"segment": segment(b, offset)}, batch_size=[b])


def lines(store):
    return store.answers_file.read_text().splitlines()


def test_round_trip(tmp_path):
    store = FeedbackStore(tmp_path)
    queries = pairs(3)
    ids = store.add_queries(queries, env_step=500, session=0, kind="preference")
    assert ids == [0, 1, 2]
    assert (tmp_path / "queries" / "00000000.pt").exists()
    store.record(2, {"label": 1.0}, teacher="human:ann", time_taken_s=1.5)
    store.record(0, {"label": torch.tensor(0.0), "mask": torch.tensor(True)},
                 teacher="human:ann", time_taken_s=2.0)
    data = store.training_set("preference")
    assert data.batch_size == torch.Size([2])
    assert data["query_id"].tolist() == [0, 2]
    assert data["label"].dtype == torch.float32 and data["label"].tolist() == [0.0, 1.0]
    assert_close(data["segment_0", "observation"], queries["segment_0", "observation"][[0, 2]])
    assert_close(data["segment_1", "action"], queries["segment_1", "action"][[0, 2]])
    assert "index" not in data["segment_0"].keys()
    (first, second) = store.answers()
    assert first["query_id"] == 2 and first["session"] == 0 and first["env_step"] == 500
    assert first["kind"] == "preference" and first["skipped"] is False
    assert first["teacher"] == "human:ann" and first["time_taken_s"] == 1.5
    assert "T" in first["wall_time"]
    assert store.pending() == [1]
    # A second batch continues the global ids.
    assert store.add_queries(singles(2), env_step=900, session=1, kind="scalar") == [3, 4]


def test_resume_rebuilds_the_same_training_set(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(4), env_step=100, session=0, kind="preference")
    store.add_queries(singles(3), env_step=200, session=1, kind="scalar")
    store.record_batch([0, 1, 2], TensorDict({"label": torch.tensor([1.0, 0.5, 0.0]),
                                              "mask": torch.tensor([True, True, False])}, [3]),
                       teacher="scripted", time_taken_s=0.3)
    store.record(5, {"rating": 3.25}, teacher="human", time_taken_s=4.0)
    before = {k: store.training_set(k) for k in ("preference", "scalar")}
    store.close()

    resumed = FeedbackStore(tmp_path)
    for kind, data in before.items():
        assert_close(resumed.training_set(kind).to_dict(), data.to_dict())
    assert resumed.training_set("scalar")["rating"].tolist() == [3.25]
    assert resumed.pending() == [3, 4, 6]
    assert resumed.num_labels() == 3 and resumed.num_labels("scalar") == 1
    assert resumed.answers() == store.answers()
    assert resumed.add_queries(pairs(1), env_step=300, session=2, kind="preference") == [7]
    summary = {s["session"]: s for s in resumed.sessions()}
    assert summary[0]["num_queries"] == 4 and summary[0]["num_skipped"] == 1
    assert summary[0]["num_labels"] == 2 and summary[1]["kinds"] == ["scalar"]


def test_recording_a_query_twice_raises(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(3), env_step=0, session=0, kind="preference")
    store.record(1, {"label": 1.0}, teacher="human", time_taken_s=1.0)
    with pytest.raises(DuplicateAnswerError, match="query 1"):
        store.record(1, {"label": 1.0}, teacher="human", time_taken_s=0.1)
    # A batch holding an answered id writes nothing at all.
    with pytest.raises(DuplicateAnswerError):
        store.record_batch([0, 1], TensorDict({"label": torch.ones(2)}, [2]),
                           teacher="scripted", time_taken_s=0.0)
    assert len(lines(store)) == 1
    assert store.pending() == [0, 2]
    with pytest.raises(KeyError, match="unknown query id 9"):
        store.record(9, {"label": 1.0}, teacher="human", time_taken_s=1.0)


def test_concurrent_double_press_counts_once(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(1), env_step=0, session=0, kind="preference")
    errors, barrier = [], threading.Barrier(4)

    def press():
        barrier.wait()
        try:
            store.record(0, {"label": 0.0}, teacher="human", time_taken_s=0.5)
        except DuplicateAnswerError as exc:
            errors.append(exc)

    threads = [threading.Thread(target=press) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(errors) == 3 and len(lines(store)) == 1 and store.num_labels() == 1


def test_skipped_answers_do_not_count_as_labels(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(2), env_step=0, session=0, kind="preference")
    store.record(0, {"mask": False}, teacher="human", time_taken_s=3.0)
    assert store.num_labels() == 0
    assert store.pending() == [1]  # a skip is an answer: never re-served
    assert len(store.training_set("preference")) == 0
    assert store.answers()[0]["skipped"] is True and store.answers()[0]["label"] is None
    store.record(1, {"label": 0.0}, teacher="human", time_taken_s=3.0)
    assert store.num_labels("preference") == 1 and store.num_labels("scalar") == 0


def test_ties_stay_half_and_invalid_labels_are_refused(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(2), env_step=0, session=0, kind="preference")
    store.record(0, {"label": 0.5}, teacher="human", time_taken_s=1.0)
    with pytest.raises(ValueError, match="not one of"):
        store.record(1, {"label": 0.7}, teacher="human", time_taken_s=1.0)
    with pytest.raises(ValueError, match="numeric 'label'"):
        store.record(1, {"rating": 1.0}, teacher="human", time_taken_s=1.0)
    store.close()
    label = FeedbackStore(tmp_path).training_set("preference")["label"]
    assert label.dtype == torch.float32 and label.tolist() == [0.5]


def test_pending_after_a_crash_are_re_served(tmp_path):
    store = FeedbackStore(tmp_path)
    queries = pairs(6, offset=7.0)
    store.add_queries(queries, env_step=0, session=0, kind="preference")
    store.record_batch(torch.tensor([0, 1, 2]), TensorDict({"label": torch.ones(3)}, [3]),
                       teacher="scripted", time_taken_s=0.0)
    del store  # a crash: no close()

    resumed = FeedbackStore(tmp_path)
    assert resumed.pending() == [3, 4, 5]
    again = resumed.pending_queries()
    assert again["query_id"].tolist() == [3, 4, 5]
    assert_close(again["segment_1", "observation"], queries["segment_1", "observation"][3:])
    assert_close(again["segment_0", "index"], queries["segment_0", "index"][3:])
    resumed.record_batch(again["query_id"], TensorDict({"label": torch.zeros(3)}, [3]),
                         teacher="scripted", time_taken_s=0.0)
    assert resumed.pending() == [] and resumed.num_labels() == 6


def test_truncated_last_line_warns_and_its_query_is_re_served(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(3), env_step=0, session=0, kind="preference")
    store.record(0, {"label": 1.0}, teacher="human", time_taken_s=1.0)
    store.close()
    with open(store.answers_file, "a") as handle:  # a crash mid-write of query 1's answer
        handle.write('{"query_id": 1, "session": 0, "env_step": 0, "kind": "prefer')

    with pytest.warns(UserWarning, match=r"answers\.jsonl, line 2: dropping a truncated"):
        resumed = FeedbackStore(tmp_path)
    assert resumed.pending() == [1, 2]
    resumed.record(1, {"label": 0.0}, teacher="human", time_taken_s=1.0)
    resumed.close()
    assert [json.loads(line)["query_id"] for line in lines(resumed)] == [0, 1]
    assert FeedbackStore(tmp_path).pending() == [2]


def test_corrupt_middle_line_raises_with_its_line_number(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(3), env_step=0, session=0, kind="preference")
    for i in range(3):
        store.record(i, {"label": 1.0}, teacher="human", time_taken_s=1.0)
    store.close()
    good = lines(store)
    store.answers_file.write_text("\n".join([good[0], "{not json", good[2]]) + "\n")
    with pytest.raises(FeedbackStoreCorruptError, match=r"answers\.jsonl, line 2: not valid JSON"):
        FeedbackStore(tmp_path)
    bad = json.loads(good[1]) | {"label": 0.7}
    store.answers_file.write_text("\n".join([good[0], json.dumps(bad), good[2]]) + "\n")
    with pytest.raises(FeedbackStoreCorruptError, match=r"line 2: label 0.7"):
        FeedbackStore(tmp_path)
    store.answers_file.write_text("\n".join([good[0], good[0], good[2]]) + "\n")
    with pytest.raises(FeedbackStoreCorruptError, match=r"line 2: a second answer for query 0"):
        FeedbackStore(tmp_path)


def test_corrupt_query_file_names_the_file(tmp_path):
    store = FeedbackStore(tmp_path)
    store.add_queries(pairs(2), env_step=0, session=0, kind="preference")
    store.close()
    (tmp_path / "queries" / "00000000.pt").write_bytes(b"\x00garbage")
    with pytest.raises(FeedbackStoreCorruptError, match=r"00000000\.pt: cannot read"):
        FeedbackStore(tmp_path)


def test_record_is_on_disk_before_close(tmp_path, monkeypatch):
    store = FeedbackStore(tmp_path)
    store.add_queries(singles(2), env_step=0, session=0, kind="scalar")
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    store.record(1, {"rating": -2.5}, teacher="human", time_taken_s=0.8)
    assert store._handle is not None and store._handle.fileno() in synced
    # Read by another handle, without closing the store.
    (line,) = lines(store)
    assert json.loads(line)["rating"] == -2.5 and json.loads(line)["query_id"] == 1
    synced.clear()
    store.record_batch([0], TensorDict({"rating": torch.tensor([1.0])}, [1]),
                       teacher="scripted", time_taken_s=0.0)
    assert synced == [store._handle.fileno()]
    assert len(lines(store)) == 2


def test_queries_are_persisted_before_any_answer(tmp_path):
    store = FeedbackStore(tmp_path)
    queries = singles(2, offset=3.0)
    store.add_queries(queries, env_step=10, session=4, kind="scalar")
    queries["segment", "observation"].zero_()  # the caller's object changing later is harmless
    fresh = FeedbackStore(tmp_path)  # another process reading the folder right away
    again = fresh.pending_queries("scalar")
    assert again["segment"].batch_size == torch.Size([2, T])
    assert again["segment", "observation"].sum() > 0
    assert not list((tmp_path / "queries").glob(".*.tmp"))
    with pytest.raises(KeyError, match="segment_0"):
        store.add_queries(singles(1), env_step=0, session=0, kind="preference")
