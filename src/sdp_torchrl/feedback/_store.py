"""A crash-safe, append-only store of feedback queries and the teacher's answers."""

from __future__ import annotations

import bisect
import json
import math
import os
import threading
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase, is_non_tensor

from sdp_torchrl.utils import now_iso

Kind = Literal["preference", "scalar"]
# The sub-TensorDicts a query of each kind holds, and the answer field it gets.
SEGMENT_KEYS: dict[str, tuple[str, ...]] = {
    "preference": ("segment_0", "segment_1"),
    "scalar": ("segment",),
}
ANSWER_FIELD: dict[str, str] = {"preference": "label", "scalar": "rating"}
KINDS: tuple[str, ...] = tuple(SEGMENT_KEYS)
PREFERENCE_LABELS = (0.0, 0.5, 1.0)  # 1 = segment_1 preferred, 0.5 = equally preferable

QUERIES_DIR = "queries"
ANSWERS_FILE = "answers.jsonl"
_FORMAT = "sdp_torchrl.feedback_queries"
_FORMAT_VERSION = 1
_REQUIRED_FIELDS = ("query_id", "kind", "skipped", "teacher", "time_taken_s")


class DuplicateAnswerError(ValueError):
    """A query that already has an answer was answered again (e.g. a double key press)."""


class FeedbackStoreCorruptError(ValueError):
    """A file of the feedback store cannot be read; the message names the file (and line)."""


@dataclass
class _QueryBatch:
    """One ``add_queries`` call: its ids are ``first_id .. first_id + len(data) - 1``."""

    first_id: int
    kind: str
    session: int
    env_step: int
    data: TensorDictBase
    file: Path

    @property
    def end_id(self) -> int:
        return self.first_id + len(self.data)


def _as_tuple(key: NestedKey) -> tuple[str, ...]:
    return (key,) if isinstance(key, str) else tuple(key)


def _as_key(key: Sequence[str]) -> NestedKey:
    return key[0] if len(key) == 1 else tuple(key)


def _fsync_dir(path: Path) -> None:
    # Makes the rename itself durable; not every platform can open a directory.
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _to_float(value: Any) -> float:
    if isinstance(value, torch.Tensor):
        if value.numel() != 1:
            raise ValueError(f"expected one number, got a tensor of shape {tuple(value.shape)}")
        return float(value.item())
    return float(value)


class FeedbackStore:
    """The persisted record of every feedback query and every answer to it.

    Human labels are the expensive resource of a human-in-the-loop run, so nothing is held
    only in memory:

    * :meth:`add_queries` writes the query segments to ``<path>/queries/<first_id>.pt``
      (temp file, ``fsync``, atomic ``os.replace``) BEFORE anyone answers them, and assigns
      global query ids (0, 1, 2, ... across the whole run).
    * :meth:`record` appends one JSON line per answer to ``<path>/answers.jsonl`` and
      flushes and ``fsync``\\ s it, so an answer is on disk the moment it is given.
      :meth:`record_batch` does the same for a scripted teacher's batch with one ``fsync``.
    * Opening an existing folder resumes: :meth:`pending` lists the persisted queries that
      were never answered (a resumed run re-serves exactly these) and :meth:`training_set`
      rebuilds the reward model's training set from disk.

    An answer line holds ``query_id``, ``session``, ``env_step``, ``kind``, ``label``
    (preference, in {0, 0.5, 1}, 1 = ``segment_1`` preferred) or ``rating`` (scalar),
    ``skipped``, ``teacher``, ``time_taken_s`` and ``wall_time`` (ISO 8601, UTC). A query is
    answered once: a second answer raises :class:`DuplicateAnswerError`. A skipped query
    (answer ``mask`` False) counts as answered but not as a label.

    Only real teacher answers live here. SDP's pseudo-labels (the reward ``r_min`` given to
    sub-optimal transitions) are never written to the store; there is deliberately no API
    for them, so :meth:`num_labels`, which the feedback budget counts, cannot include them.

    A corrupt file raises :class:`FeedbackStoreCorruptError` naming the file (and for
    ``answers.jsonl`` the line and what is wrong). The one exception is a truncated final
    line, which is what a crash during a write leaves: it is dropped with a warning, cut
    from the file, and its query becomes pending again, so the question is asked again.

    :meth:`record`, :meth:`record_batch` and :meth:`add_queries` hold a lock, so a web UI
    thread may record while the training loop reads.

    Args:
        path: the store's folder (created if missing; loaded if it holds a store).

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> seg = lambda: TensorDict({"observation": torch.zeros(2, 5, 3),
        ...                           "action": torch.zeros(2, 5, 1)}, [2, 5])
        >>> queries = TensorDict({"segment_0": seg(), "segment_1": seg()}, [2])
        >>> store = FeedbackStore(tempfile.mkdtemp())
        >>> store.add_queries(queries, env_step=1000, session=0, kind="preference")
        [0, 1]
        >>> store.record(0, {"label": 1.0}, teacher="human", time_taken_s=2.5)
        >>> store.pending(), store.num_labels()
        ([1], 1)
        >>> store.training_set("preference")["label"]
        tensor([1.])
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.queries_dir = self.path / QUERIES_DIR
        self.answers_file = self.path / ANSWERS_FILE
        self.queries_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.RLock()
        self._batches: list[_QueryBatch] = []
        self._answers: dict[int, dict[str, Any]] = {}
        self._answer_order: list[int] = []
        self._handle = None
        self._load_queries()
        self._load_answers()

    # --------------------------------------------------------------------------- loading
    def _load_queries(self) -> None:
        for tmp in sorted(self.queries_dir.glob(".*.tmp")):
            # add_queries crashed before its rename: no id was handed out for these.
            warnings.warn(f"{tmp}: removing an unfinished query file (a crash while "
                          "writing it; its queries were never served).", stacklevel=3)
            tmp.unlink()
        batches = [self._read_query_file(file) for file in sorted(self.queries_dir.glob("*.pt"))]
        batches.sort(key=lambda b: b.first_id)
        expected = 0
        for batch in batches:
            if batch.first_id != expected:
                what = "overlap" if batch.first_id < expected else "gap"
                raise FeedbackStoreCorruptError(
                    f"{batch.file}: query ids start at {batch.first_id}, expected {expected} "
                    f"(an id {what} between query files).")
            expected = batch.end_id
        self._batches = batches

    def _read_query_file(self, file: Path) -> _QueryBatch:
        try:
            blob = torch.load(file, map_location="cpu", weights_only=True)
        except Exception as exc:  # any unreadable file: name it
            raise FeedbackStoreCorruptError(
                f"{file}: cannot read this query file ({type(exc).__name__}: {exc}).") from exc
        try:
            if not isinstance(blob, dict) or blob.get("format") != _FORMAT:
                raise ValueError(f"not a {_FORMAT} file")
            if blob["version"] > _FORMAT_VERSION:
                raise ValueError(f"format version {blob['version']} is newer than this "
                                 f"library's ({_FORMAT_VERSION})")
            if blob["kind"] not in KINDS:
                raise ValueError(f"unknown kind {blob['kind']!r}")
            data = TensorDict(batch_size=list(blob["batch_size"]))
            for key, size in sorted(blob["sub_batch_sizes"], key=lambda item: len(item[0])):
                data.set(_as_key(key), TensorDict(batch_size=list(size)))
            for key, value in blob["tensors"]:
                data.set(_as_key(key), value)
            missing = [k for k in SEGMENT_KEYS[blob["kind"]] if k not in data.keys()]
            if missing:
                raise ValueError(f"a {blob['kind']} query needs {missing}")
            first_id = int(blob["first_id"])
            if file.stem != f"{first_id:08d}":
                raise ValueError(f"it holds ids from {first_id} but is named {file.name}")
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise FeedbackStoreCorruptError(f"{file}: invalid query file ({exc}).") from exc
        return _QueryBatch(first_id, blob["kind"], int(blob["session"]), int(blob["env_step"]),
                           data, file)

    def _load_answers(self) -> None:
        if not self.answers_file.exists():
            return
        raw = self.answers_file.read_bytes()
        lines = raw.split(b"\n")
        # Every write ends with "\n", so only the last piece can lack one: a crash mid-write.
        complete, tail = lines[:-1], lines[-1]
        for number, line in enumerate(complete, start=1):
            if not line.strip():
                continue
            try:
                record = self._parse_line(line)
            except ValueError as exc:
                raise FeedbackStoreCorruptError(
                    f"{self.answers_file}, line {number}: {exc}. Fix or remove that line "
                    "(the query then becomes pending and is asked again).") from exc
            self._add_record(record)
        if tail.strip():
            number = len(complete) + 1
            try:
                record = self._parse_line(tail)
            except ValueError:
                warnings.warn(
                    f"{self.answers_file}, line {number}: dropping a truncated final line "
                    f"(a crash while writing it: {tail[:80]!r}); its query is pending again "
                    "and will be re-served.", stacklevel=3)
                with open(self.answers_file, "r+b") as handle:
                    handle.truncate(len(raw) - len(tail))
                    handle.flush()
                    os.fsync(handle.fileno())
            else:  # complete JSON, only the newline is missing
                self._add_record(record)
                with open(self.answers_file, "ab") as handle:
                    handle.write(b"\n")
                    handle.flush()
                    os.fsync(handle.fileno())

    def _parse_line(self, line: bytes) -> dict[str, Any]:
        try:
            record = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"not valid JSON ({exc})") from exc
        if not isinstance(record, dict):
            raise ValueError(f"expected a JSON object, got {type(record).__name__}")
        missing = [f for f in _REQUIRED_FIELDS if f not in record]
        if missing:
            raise ValueError(f"missing fields {missing}")
        query_id = record["query_id"]
        if not isinstance(query_id, int) or isinstance(query_id, bool):
            raise ValueError(f"query_id must be an integer, got {query_id!r}")
        batch = self._batch_of(query_id)
        if batch is None:
            raise ValueError(f"answer for query {query_id}, which no file under "
                             f"{self.queries_dir} holds")
        if record["kind"] != batch.kind:
            raise ValueError(f"kind {record['kind']!r} but query {query_id} is a "
                             f"{batch.kind} query")
        if query_id in self._answers:
            raise ValueError(f"a second answer for query {query_id}")
        if not isinstance(record["skipped"], bool):
            raise ValueError(f"skipped must be true or false, got {record['skipped']!r}")
        field = ANSWER_FIELD[batch.kind]
        if not record["skipped"]:
            self._check_value(batch.kind, record.get(field))
        return record

    @staticmethod
    def _check_value(kind: str, value: Any) -> float:
        field = ANSWER_FIELD[kind]
        if value is None or isinstance(value, bool):
            raise ValueError(f"a {kind} answer needs a numeric {field!r}, got {value!r}")
        try:
            value = _to_float(value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{field} {value!r} is not a number ({exc})") from exc
        if kind == "preference" and value not in PREFERENCE_LABELS:
            raise ValueError(f"label {value} is not one of {PREFERENCE_LABELS} "
                             "(1 = segment_1 preferred, 0.5 = tie)")
        if not math.isfinite(value):
            raise ValueError(f"{field} {value} is not finite")
        return value

    def _add_record(self, record: dict[str, Any]) -> None:
        self._answers[record["query_id"]] = record
        self._answer_order.append(record["query_id"])

    def _batch_of(self, query_id: int) -> _QueryBatch | None:
        starts = [b.first_id for b in self._batches]
        i = bisect.bisect_right(starts, query_id) - 1
        if i < 0 or query_id >= self._batches[i].end_id:
            return None
        return self._batches[i]

    # --------------------------------------------------------------------------- queries
    @property
    def num_queries(self) -> int:
        """Number of persisted queries (answered or not)."""
        return self._batches[-1].end_id if self._batches else 0

    def add_queries(
        self,
        queries: TensorDictBase,
        *,
        env_step: int,
        session: int,
        kind: Kind,
    ) -> list[int]:
        """Persists a batch of queries before they are shown to any teacher.

        Args:
            queries: a query batch of batch ``[B]``: ``segment_0``/``segment_1``
                (preference) or ``segment`` (scalar), each of batch ``[B, T]``. Every tensor
                field is saved (e.g. ``index``, the true ``reward`` for scripted teachers,
                a simulator state for rendering).
            env_step: environment steps taken when the queries were drawn.
            session: the feedback session (PEBBLE's reward-model update round) they belong to.
            kind: ``"preference"`` or ``"scalar"``.

        Returns:
            The new global query ids, in the batch's order.
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}.")
        if queries.batch_dims != 1 or len(queries) == 0:
            raise ValueError(f"queries must have a non-empty batch [B], got batch size "
                             f"{tuple(queries.batch_size)}.")
        missing = [k for k in SEGMENT_KEYS[kind] if k not in queries.keys()]
        if missing:
            raise KeyError(f"a {kind} query batch needs {list(SEGMENT_KEYS[kind])}; "
                           f"missing {missing}.")
        tensors, sub_batch_sizes = [], []
        for key, value in queries.items(include_nested=True):
            if is_non_tensor(value):
                raise TypeError(f"query field {key!r} is not a tensor; the store saves "
                                "tensors only.")
            if isinstance(value, TensorDictBase):
                sub_batch_sizes.append((_as_tuple(key), list(value.batch_size)))
            elif isinstance(value, torch.Tensor):
                # clone: a view would otherwise save its whole parent storage
                tensors.append((_as_tuple(key), value.detach().to("cpu").clone()))
            else:
                raise TypeError(f"query field {key!r} is a {type(value).__name__}; the "
                                "store saves tensors only.")
        with self._lock:
            first_id = self.num_queries
            blob = {
                "format": _FORMAT, "version": _FORMAT_VERSION, "first_id": first_id,
                "kind": kind, "session": int(session), "env_step": int(env_step),
                "wall_time": now_iso(), "batch_size": list(queries.batch_size),
                "sub_batch_sizes": sub_batch_sizes, "tensors": tensors,
            }
            final = self.queries_dir / f"{first_id:08d}.pt"
            tmp = self.queries_dir / f".{final.name}.tmp"
            with open(tmp, "wb") as handle:
                torch.save(blob, handle)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, final)
            _fsync_dir(self.queries_dir)
            # Keep what was written (not the caller's object, which may change later).
            data = self._read_query_file(final).data
            self._batches.append(_QueryBatch(first_id, kind, int(session), int(env_step),
                                             data, final))
            return list(range(first_id, first_id + len(queries)))

    def _gather(self, ids: Sequence[int], kind: str | None = None) -> TensorDict:
        """The stored queries ``ids`` (all of one kind), with a ``query_id`` field.

        With no ids, an empty batch shaped like the stored queries of ``kind`` (if any).
        """
        parts = []
        for batch in self._batches:
            rows = [i - batch.first_id for i in ids if batch.first_id <= i < batch.end_id]
            if rows:
                part = batch.data[torch.tensor(rows)]
                part.set("query_id", torch.tensor(rows, dtype=torch.int64) + batch.first_id)
                parts.append(part)
        if not parts:
            like = [b for b in self._batches if b.kind == kind]
            if like:
                empty = like[0].data[:0]
                empty.set("query_id", torch.zeros(0, dtype=torch.int64))
                return empty
            return TensorDict({"query_id": torch.zeros(0, dtype=torch.int64)}, batch_size=[0])
        return torch.cat(parts) if len(parts) > 1 else parts[0]

    def _kind_of(self, query_id: int) -> str:
        batch = self._batch_of(query_id)
        if batch is None:
            raise KeyError(f"unknown query id {query_id}: the store holds ids "
                           f"0..{self.num_queries - 1}.")
        return batch.kind

    def pending(self, kind: Kind | None = None) -> list[int]:
        """Ids of the persisted queries without an answer (ascending).

        Args:
            kind: only queries of this kind (all kinds if None).
        """
        with self._lock:
            return [i for b in self._batches if kind is None or b.kind == kind
                    for i in range(b.first_id, b.end_id) if i not in self._answers]

    def pending_queries(self, kind: Kind | None = None) -> TensorDict:
        """The pending queries as one query batch, with a ``query_id`` int64 field.

        Args:
            kind: only queries of this kind; needed when pending queries of both kinds exist.
        """
        with self._lock:
            ids = self.pending(kind)
            kinds = {self._kind_of(i) for i in ids}
            if len(kinds) > 1:
                raise ValueError(f"pending queries of kinds {sorted(kinds)}: pass kind=.")
            return self._gather(ids, kind if kind is not None else next(iter(kinds), None))

    # --------------------------------------------------------------------------- answers
    def _make_record(self, query_id: int, value: Any, mask: bool, teacher: str,
                     time_taken_s: float) -> dict[str, Any]:
        batch = self._batch_of(int(query_id))
        if batch is None:
            raise KeyError(f"unknown query id {query_id}: the store holds ids "
                           f"0..{self.num_queries - 1}.")
        query_id = int(query_id)
        if query_id in self._answers:
            raise DuplicateAnswerError(
                f"query {query_id} already has an answer "
                f"({self._answers[query_id]}); an answer is recorded once.")
        skipped = not bool(mask)
        number = None if skipped else self._check_value(batch.kind, value)
        return {
            "query_id": query_id, "session": batch.session, "env_step": batch.env_step,
            "kind": batch.kind, ANSWER_FIELD[batch.kind]: number, "skipped": skipped,
            "teacher": str(teacher), "time_taken_s": float(time_taken_s),
            "wall_time": now_iso(),
        }

    def _write(self, records: list[dict[str, Any]]) -> None:
        payload = "".join(json.dumps(r, allow_nan=False) + "\n" for r in records)
        if self._handle is None:
            self._handle = open(self.answers_file, "ab")
        self._handle.write(payload.encode("utf-8"))
        self._handle.flush()
        os.fsync(self._handle.fileno())
        for record in records:
            self._add_record(record)

    def record(
        self,
        query_id: int,
        answer: Mapping[str, Any],
        *,
        teacher: str,
        time_taken_s: float,
    ) -> None:
        """Appends one answer to ``answers.jsonl`` and ``fsync``\\ s it.

        Args:
            query_id: the id :meth:`add_queries` returned.
            answer: ``{"label": l}`` (preference, ``l`` in {0, 0.5, 1}) or
                ``{"rating": r}`` (scalar), plus optionally ``"mask"``: False = skipped
                (then the value may be missing). Tensors of one element are accepted.
            teacher: who answered (e.g. ``"human:alice"``, ``"scripted_preference"``).
            time_taken_s: seconds the teacher spent on this query.

        Raises:
            DuplicateAnswerError: the query already has an answer.
            KeyError: unknown query id.
            ValueError: a missing or invalid value (a label outside {0, 0.5, 1}, a
                non-finite rating).
        """
        mask = answer.get("mask", True)
        mask = bool(mask.item()) if isinstance(mask, torch.Tensor) else bool(mask)
        with self._lock:
            kind = self._kind_of(int(query_id))
            record = self._make_record(query_id, answer.get(ANSWER_FIELD[kind]), mask,
                                       teacher, time_taken_s)
            self._write([record])

    def record_batch(
        self,
        ids: Sequence[int] | torch.Tensor,
        answers: TensorDictBase,
        *,
        teacher: str,
        time_taken_s: float,
    ) -> None:
        """Appends a batch of answers (a scripted teacher's) with a single ``fsync``.

        Nothing is written unless every answer is valid.

        Args:
            ids: query ids, one per row of ``answers``.
            answers: the teacher's output, batch ``[B]``: ``label`` or ``rating`` plus
                optionally ``mask`` (False = skipped).
            teacher: who answered.
            time_taken_s: seconds spent on the whole batch; each line records an even share,
                unless ``answers`` holds a per-query ``time_taken_s``.
        """
        ids = [int(i) for i in (ids.tolist() if isinstance(ids, torch.Tensor) else ids)]
        if len(ids) != len(answers):
            raise ValueError(f"{len(ids)} ids but {len(answers)} answers.")
        if len(set(ids)) != len(ids):
            raise DuplicateAnswerError(f"the same query id appears twice in {ids}.")
        if not ids:
            return
        masks = answers.get("mask", None)
        masks = [True] * len(ids) if masks is None else masks.reshape(-1).bool().tolist()
        # A human teacher times each query itself ("time_taken_s" [B]); keep its numbers.
        times = answers.get("time_taken_s", None)
        times = ([float(time_taken_s) / len(ids)] * len(ids) if times is None
                 else times.reshape(-1).tolist())
        with self._lock:
            records = []
            for row, (query_id, mask) in enumerate(zip(ids, masks, strict=True)):
                field = ANSWER_FIELD[self._kind_of(query_id)]
                values = answers.get(field, None)
                value = None if values is None else values.reshape(len(ids), -1)[row]
                records.append(self._make_record(query_id, value, mask, teacher, times[row]))
            self._write(records)

    # --------------------------------------------------------------------------- reading
    def num_labels(self, kind: Kind | None = None) -> int:
        """Answered and not skipped queries: what counts toward the feedback budget.

        Args:
            kind: count only this kind (both if None).
        """
        with self._lock:
            return sum(1 for r in self._answers.values()
                       if not r["skipped"] and (kind is None or r["kind"] == kind))

    def answers(self) -> list[dict[str, Any]]:
        """Every answer line, in the order they were recorded (copies)."""
        with self._lock:
            return [dict(self._answers[i]) for i in self._answer_order]

    def sessions(self) -> list[dict[str, Any]]:
        """One summary per session: kinds, env step, queries, answered, labels, skipped."""
        with self._lock:
            summary: dict[int, dict[str, Any]] = {}
            for batch in self._batches:
                s = summary.setdefault(batch.session, {
                    "session": batch.session, "kinds": [], "env_step": batch.env_step,
                    "num_queries": 0, "num_answered": 0, "num_labels": 0, "num_skipped": 0,
                    "teachers": []})
                if batch.kind not in s["kinds"]:
                    s["kinds"].append(batch.kind)
                s["env_step"] = min(s["env_step"], batch.env_step)
                s["num_queries"] += len(batch.data)
                for i in range(batch.first_id, batch.end_id):
                    record = self._answers.get(i)
                    if record is None:
                        continue
                    s["num_answered"] += 1
                    s["num_skipped" if record["skipped"] else "num_labels"] += 1
                    if record["teacher"] not in s["teachers"]:
                        s["teachers"].append(record["teacher"])
            return [summary[k] for k in sorted(summary)]

    def training_set(
        self,
        kind: Kind,
        *,
        keys: Sequence[NestedKey] = ("observation", "action", "reward"),
    ) -> TensorDict:
        """Rebuilds the reward model's training set from the store (skipped ones excluded).

        Args:
            kind: ``"preference"``: batch ``[N]`` with ``segment_0``, ``segment_1`` and a
                float32 ``label``; ``"scalar"``: ``segment`` and a float32 ``rating``.
            keys: segment fields to keep (those absent are left out; the true ``reward``
                is for diagnostics only and must never reach the reward loss).

        Returns:
            The labelled queries in query-id order, with a ``query_id`` int64 field.
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}.")
        field = ANSWER_FIELD[kind]
        with self._lock:
            ids = sorted(i for i, r in self._answers.items()
                         if r["kind"] == kind and not r["skipped"])
            data = self._gather(ids, kind)
            out = TensorDict({"query_id": data.get("query_id")}, batch_size=data.batch_size)
            for name in SEGMENT_KEYS[kind]:
                if name in data.keys():
                    out.set(name, data.get(name).select(*keys, strict=False))
            out.set(field, torch.tensor([self._answers[i][field] for i in ids],
                                        dtype=torch.float32))
            return out

    # --------------------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Closes the answers file (every answer is already on disk)."""
        with self._lock:
            if self._handle is not None:
                self._handle.close()
                self._handle = None

    def __enter__(self) -> FeedbackStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(path={str(self.path)!r}, queries={self.num_queries}, "
                f"answered={len(self._answers)}, labels={self.num_labels()})")
