"""The human teacher's write-ahead log: one fsync'ed JSON line per answer, once per query."""

from __future__ import annotations

import fcntl
import json
import math
import os
import threading
import warnings
from pathlib import Path
from typing import Any

from sdp_torchrl.feedback._store import _now_iso

# Keys a participant presses map to these (1 = segment_1 preferred, as in the store).
CHOICES: dict[str, float | None] = {"first": 0.0, "second": 1.0, "equal": 0.5, "skip": None}


class AlreadyAnsweredError(ValueError):
    """The query has an answer already (a double key press or a replayed request)."""


LOCK_FILE = "teacher.lock"


class FolderInUseError(RuntimeError):
    """A live process (a labelling page) holds the human folder of a run."""


def lock_folder(folder: str | os.PathLike) -> Any:
    """Takes the run's human folder for this process; returns the handle that holds it.

    An ``flock`` is released by the kernel when its process dies, so a crashed run never
    leaves the folder locked. Closing the returned handle releases it.

    Raises:
        FolderInUseError: another live process (or teacher) holds the folder.
    """
    path = Path(folder) / LOCK_FILE
    handle = open(path, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise FolderInUseError(
            f"{folder} is in use by a running labelling page (training is waiting on it). "
            "Stop that run first (Ctrl-C), then retry.") from None
    return handle


# The feedback store's clock: answers in the journal and the store carry the same format.
now_iso = _now_iso


def _parse(path: Path) -> tuple[dict[int, dict[str, Any]], int, bool]:
    """(records by query id, bytes of whole good lines, whether the last line is cut)."""
    records: dict[int, dict[str, Any]] = {}
    lines = path.read_bytes().split(b"\n")
    good_bytes = 0
    for number, line in enumerate(lines, start=1):
        last = number == len(lines)
        if not line.strip():
            good_bytes += len(line) + (0 if last else 1)
            continue
        try:
            record = json.loads(line)
            query_id = int(record["query_id"])
        except (ValueError, KeyError, TypeError) as exc:
            if last:  # no newline yet: the write was cut short
                return records, good_bytes, True
            raise ValueError(f"{path}, line {number}: not an answer record "
                             f"({type(exc).__name__}: {exc}).") from exc
        if query_id in records:
            raise ValueError(f"{path}, line {number}: query {query_id} answered twice.")
        records[query_id] = record
        good_bytes += len(line) + (0 if last else 1)
    return records, good_bytes, False


class AnswerJournal:
    """Answers as they are given, append-only, ``fsync``\\ ed line by line.

    The journal is written BEFORE the training loop hears the answer, so a crash of the
    server or of training loses no answer; a reopened journal knows which queries are
    answered, and :meth:`record` refuses a second answer to the same query id.

    A truncated final line (a crash during a write) is dropped with a warning and cut from
    the file; any other unreadable line raises ``ValueError`` naming the file and line.

    Args:
        path: the ``.jsonl`` file (created with its folder if missing).

    Examples:
        >>> import tempfile, os
        >>> journal = AnswerJournal(os.path.join(tempfile.mkdtemp(), "answers.jsonl"))
        >>> journal.record(3, "second", time_taken_s=1.5)["label"]
        1.0
        >>> 3 in journal, len(journal)
        (True, 1)
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._records: dict[int, dict[str, Any]] = {}
        self._load()
        self._handle = open(self.path, "ab")

    def _load(self) -> None:
        if not self.path.exists():
            return
        self._records, good_bytes, truncated = _parse(self.path)
        if truncated:
            warnings.warn(f"{self.path}: dropping a truncated last line (a crash while "
                          "writing it); that query is asked again.", stacklevel=3)
            with open(self.path, "r+b") as handle:
                handle.truncate(good_bytes)

    @staticmethod
    def read(path: str | os.PathLike) -> dict[int, dict[str, Any]]:
        """The answers in the journal ``path`` by query id, without touching the file.

        A truncated last line is ignored (a live writer may be in the middle of it); a
        missing file holds no answers.

        Raises:
            ValueError: an unreadable line other than the last, or a query answered twice.
        """
        path = Path(path)
        return _parse(path)[0] if path.exists() else {}

    def record(self, query_id: int, choice: str, *, time_taken_s: float,
               **extra: Any) -> dict[str, Any]:
        """Appends and ``fsync``\\ s the answer to one query; returns the line written.

        Args:
            query_id: the feedback store's id of the query.
            choice: ``"first"``, ``"second"``, ``"equal"`` or ``"skip"``.
            time_taken_s: seconds the participant spent on the query.
            **extra: further JSON fields (participant, session, ...).

        Raises:
            AlreadyAnsweredError: the query has an answer.
            ValueError: an unknown choice or a negative or non-finite time.
        """
        if choice not in CHOICES:
            raise ValueError(f"choice must be one of {sorted(CHOICES)}, got {choice!r}.")
        time_taken_s = float(time_taken_s)
        if not math.isfinite(time_taken_s) or time_taken_s < 0:
            raise ValueError(f"time_taken_s must be finite and >= 0, got {time_taken_s}.")
        query_id = int(query_id)
        record = {"query_id": query_id, "choice": choice, "label": CHOICES[choice],
                  "skipped": choice == "skip", "time_taken_s": time_taken_s,
                  "wall_time": now_iso(), **extra}
        line = (json.dumps(record, allow_nan=False) + "\n").encode("utf-8")
        with self._lock:
            if query_id in self._records:
                raise AlreadyAnsweredError(f"query {query_id} is answered already.")
            self._handle.write(line)
            self._handle.flush()
            os.fsync(self._handle.fileno())
            self._records[query_id] = record
        return dict(record)

    def get(self, query_id: int) -> dict[str, Any] | None:
        """The answer to ``query_id`` (a copy), or None."""
        with self._lock:
            record = self._records.get(int(query_id))
            return None if record is None else dict(record)

    def __contains__(self, query_id: object) -> bool:
        with self._lock:
            return int(query_id) in self._records  # type: ignore[call-overload]

    def __len__(self) -> int:
        with self._lock:
            return len(self._records)

    def close(self) -> None:
        """Closes the file (every answer is already on disk)."""
        with self._lock:
            if not self._handle.closed:
                self._handle.close()
