"""The human teacher's write-ahead log: one fsync'ed JSON line per answer, once per query."""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import os
import threading
import warnings
from pathlib import Path
from typing import IO, Any

from sdp_torchrl.utils import now_iso

# Keys a participant presses map to these (1 = segment_1 preferred, as in the store).
CHOICES: dict[str, float | None] = {"first": 0.0, "second": 1.0, "equal": 0.5, "skip": None}


class AlreadyAnsweredError(ValueError):
    """The query has an answer already (a double key press or a replayed request)."""


LOCK_FILE = "teacher.lock"


class FolderInUseError(RuntimeError):
    """A live process (a labelling page) holds the human folder of a run."""


class RunMismatchError(ValueError):
    """A human folder (its journal or its clips) belongs to another run than the store's."""


def run_fingerprint(run_dir: str | os.PathLike) -> str:
    """A run's identity: the SHA-256 of its first persisted query file.

    Query files are written once (atomically) and never changed, and a new run draws new
    segments at a new time, so two runs never share it; no extra state is needed.

    Raises:
        FileNotFoundError: ``run_dir`` has no feedback store with queries.
    """
    files = sorted((Path(run_dir) / "feedback" / "queries").glob("*.pt"))
    if not files:
        raise FileNotFoundError(f"{run_dir} holds no feedback queries (no "
                                "feedback/queries/*.pt): not a run that has asked anything.")
    return hashlib.sha256(files[0].read_bytes()).hexdigest()


def check_run(records: dict[int, dict[str, Any]], run_id: str, path: str | os.PathLike) -> None:
    """Refuses answers in ``records`` (read from ``path``) that another run gave.

    Raises:
        RunMismatchError: a record carries another ``run_id``, or none (a line written
            before answers were stamped with their run).
    """
    foreign = sorted(qid for qid, record in records.items() if record.get("run_id") != run_id)
    if not foreign:
        return
    other = records[foreign[0]].get("run_id")
    shown = ", ".join(map(str, foreign[:5])) + (", ..." if len(foreign) > 5 else "")
    whose = (f"run {other[:12]}..." if isinstance(other, str)
             else "no run (written before answers carried their run id)")
    raise RunMismatchError(
        f"{path} holds answers to queries {shown} from {whose}, not from this run "
        f"({run_id[:12]}...): they were never given to this run's queries. If the feedback "
        f"store was moved away to start afresh, move {Path(path).parent} away too; to resume "
        "the other run, put its feedback store back.")


def private_dir(path: str | os.PathLike) -> Path:
    """Creates ``path`` (and parents) and makes it readable by its owner only (0700).

    The human folder holds the page's log and the participant's answers: other local users
    have no business there.
    """
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(path, 0o700)
    return path


def open_private(path: str | os.PathLike, mode: str = "a", **kwargs: Any) -> IO[Any]:
    """``open(path, mode)`` for a file that only its owner may read (created 0600).

    Args:
        path: the file.
        mode: ``"a"``, ``"ab"``, ``"a+"``, ``"w"`` or ``"wb"``.
        **kwargs: passed to :func:`os.fdopen` (``encoding=``).
    """
    flags = os.O_CREAT | (os.O_RDWR if "+" in mode else os.O_WRONLY)
    flags |= os.O_APPEND if mode.startswith("a") else os.O_TRUNC
    fd = os.open(path, flags, 0o600)
    try:
        os.fchmod(fd, 0o600)  # an existing file keeps its mode otherwise
        return os.fdopen(fd, mode, **kwargs)
    except BaseException:
        os.close(fd)
        raise


def lock_folder(folder: str | os.PathLike) -> Any:
    """Takes the run's human folder for this process; returns the handle that holds it.

    An ``flock`` is released by the kernel when its process dies, so a crashed run never
    leaves the folder locked. Closing the returned handle releases it.

    Raises:
        FolderInUseError: another live process (or teacher) holds the folder.
    """
    path = Path(folder) / LOCK_FILE
    handle = open_private(path, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise FolderInUseError(
            f"{folder} is in use by a running labelling page (training is waiting on it). "
            "Stop that run first (Ctrl-C), then retry.") from None
    return handle



def is_duration(value: Any) -> bool:
    """Whether ``value`` is a real number of seconds: finite, >= 0, and no bool.

    A JSON integer can have hundreds of digits; ``float`` of it overflows, which counts as
    not finite here instead of raising.
    """
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value)) and value >= 0
    except OverflowError:
        return False


def _parse(path: Path) -> tuple[dict[int, dict[str, Any]], int, str]:
    """(records by query id, bytes of whole good lines, the state of the last line).

    The state is ``"ok"``, ``"cut"`` (a write was cut short: drop it) or ``"unterminated"``
    (a whole record whose newline was lost: keep it, and add the newline).
    """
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
        except (ValueError, KeyError, TypeError, RecursionError) as exc:
            if last:  # no newline yet: the write was cut short
                return records, good_bytes, "cut"
            raise ValueError(f"{path}, line {number}: not an answer record "
                             f"({type(exc).__name__}: {exc}).") from exc
        if query_id in records:
            raise ValueError(f"{path}, line {number}: query {query_id} answered twice.")
        records[query_id] = record
        good_bytes += len(line) + (0 if last else 1)
        if last:  # a whole record, but the newline after it never reached the disk
            return records, good_bytes, "unterminated"
    return records, good_bytes, "ok"


class AnswerJournal:
    """Answers as they are given, append-only, ``fsync``\\ ed line by line.

    The journal is written BEFORE the training loop hears the answer, so a crash of the
    server or of training loses no answer; a reopened journal knows which queries are
    answered, and :meth:`record` refuses a second answer to the same query id.

    A truncated final line (a crash during a write) is dropped with a warning and cut from
    the file; a whole final line that lost only its newline is kept and the newline added
    (as :class:`~sdp_torchrl.feedback.FeedbackStore` does), so the next answer starts a
    line of its own. Any other unreadable line raises ``ValueError`` naming the file and
    line. The file is created readable by its owner only (0600).

    Once bound to a run (``run_id``, or :meth:`bind_run`), every line written carries the
    run's fingerprint (:func:`run_fingerprint`), and answers of another run are refused.

    Args:
        path: the ``.jsonl`` file (created with its folder if missing).
        run_id: the run whose answers this journal holds; None binds none yet.

    Examples:
        >>> import tempfile, os
        >>> journal = AnswerJournal(os.path.join(tempfile.mkdtemp(), "answers.jsonl"))
        >>> journal.record(3, "second", time_taken_s=1.5)["label"]
        1.0
        >>> 3 in journal, len(journal)
        (True, 1)
    """

    def __init__(self, path: str | os.PathLike, run_id: str | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._records: dict[int, dict[str, Any]] = {}
        self.run_id: str | None = None
        self._load()
        self._handle = open_private(self.path, "ab")
        if run_id is not None:
            try:
                self.bind_run(run_id)
            except RunMismatchError:
                self._handle.close()
                raise

    def _load(self) -> None:
        if not self.path.exists():
            return
        self._records, good_bytes, last = _parse(self.path)
        if last == "cut":
            warnings.warn(f"{self.path}: dropping a truncated last line (a crash while "
                          "writing it); that query is asked again.", stacklevel=3)
            with open(self.path, "r+b") as handle:
                handle.truncate(good_bytes)
        elif last == "unterminated":
            with open(self.path, "ab") as handle:
                handle.write(b"\n")
                handle.flush()
                os.fsync(handle.fileno())

    def bind_run(self, run_id: str) -> None:
        """Ties the journal to the run ``run_id``: later lines carry it, and it must be the
        run of every line already written.

        Raises:
            RunMismatchError: a line was written for another run (or before lines carried
                their run).
        """
        with self._lock:
            check_run(self._records, run_id, self.path)
            self.run_id = run_id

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
        if not is_duration(time_taken_s):
            raise ValueError(f"time_taken_s must be finite and >= 0, got {time_taken_s!r:.40}.")
        time_taken_s = float(time_taken_s)
        query_id = int(query_id)
        record = {"query_id": query_id, "choice": choice, "label": CHOICES[choice],
                  "skipped": choice == "skip", "time_taken_s": time_taken_s,
                  "wall_time": now_iso(), **extra}
        if self.run_id is not None:
            record["run_id"] = self.run_id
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

    @property
    def labels(self) -> int:
        """How many answers are labels (not skipped): what a run's budget counts."""
        with self._lock:
            return sum(not record.get("skipped") for record in self._records.values())

    def close(self) -> None:
        """Closes the file (every answer is already on disk)."""
        with self._lock:
            if not self._handle.closed:
                self._handle.close()
