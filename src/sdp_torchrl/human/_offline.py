"""Offline labelling: export a run's pending queries, label them elsewhere, import the labels.

The folder that travels holds clips, ``manifest.json`` (query ids, the task, the texts and
a fingerprint of the run, never the method) and, once labelled, ``labels.jsonl`` in the
answer journal's format. Importing writes the labels into the run's
``human/answers.jsonl``; the next resume of the run then takes them exactly as if they had
been given in the browser (:class:`~sdp_torchrl.human.HumanTeacher` serves only queries
without a journal line).
"""

from __future__ import annotations

import json
import os
import sys
import time
import webbrowser
from pathlib import Path
from typing import IO, Any

import yaml

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human._clips import DEFAULT_FPS, ClipRenderer
from sdp_torchrl.human._journal import (
    CHOICES,
    AnswerJournal,
    RunMismatchError,
    check_run,
    is_duration,
    lock_folder,
    now_iso,
    private_dir,
    run_fingerprint,
)
from sdp_torchrl.human._server import LabelServer
from sdp_torchrl.human._teacher import JOURNAL_FILE
from sdp_torchrl.human._texts import StudyTexts, study_texts

MANIFEST_FILE = "manifest.json"
LABELS_FILE = "labels.jsonl"
# Neutral on purpose: the folder goes to the participant, and the package's name says "sdp".
_FORMAT = "offline_label_queries"
_VERSION = 1
# What a person types in the terminal flow, for each choice of the journal.
KEYS: dict[str, str] = {"1": "first", "first": "first", "2": "second", "second": "second",
                        "e": "equal", "=": "equal", "equal": "equal", "s": "skip",
                        "skip": "skip"}


class OfflineLabelError(ValueError):
    """An export folder or its labels do not fit the run (each problem is listed)."""


def _run_env_id(run_dir: Path, env_id: str | None) -> str:
    if env_id is not None:
        return env_id
    config = run_dir / "config.yaml"
    try:
        return str(yaml.safe_load(config.read_text())["env_id"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ValueError(f"cannot read env_id from {config} ({exc}); pass env_id.") from exc


def _run_participant(run_dir: Path) -> str | None:
    try:
        return str(yaml.safe_load((run_dir / "config.yaml").read_text())["human"]["participant"])
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def export_queries(run_dir: str | os.PathLike, folder: str | os.PathLike, *,
                   env_id: str | None = None, clip_size: int = 256,
                   fps: float = DEFAULT_FPS, speed: float = 1.0) -> dict[str, Any]:
    """Renders a run's unanswered preference queries to ``folder`` with a manifest.

    Queries answered in the store, or in the run's journal (given in the browser before a
    crash), are left out. The manifest is written last, so a folder without one is an
    unfinished export.

    Args:
        run_dir: the run (holds ``feedback/`` and, if human, ``human/``).
        folder: a new or empty folder to export into.
        env_id: the task; read from ``run_dir/config.yaml`` if None.
        clip_size: frame side in pixels (a multiple of 16).
        fps: playback rate at ``speed`` 1.
        speed: playback speed factor.

    Returns:
        The manifest written to ``folder/manifest.json``.

    Raises:
        FileNotFoundError: ``run_dir`` has no feedback store with queries.
        FileExistsError: ``folder`` is not empty.
        OfflineLabelError: nothing is pending, pending queries are not preferences, or
            the run's journal holds another run's answers.
    """
    run_dir, folder = Path(run_dir), Path(folder)
    run_id = run_fingerprint(run_dir)
    env_id = _run_env_id(run_dir, env_id)
    if folder.exists() and any(folder.iterdir()):
        raise FileExistsError(f"{folder} is not empty; export into a new folder.")
    journal_path = run_dir / "human" / JOURNAL_FILE
    journal = AnswerJournal.read(journal_path)
    try:
        check_run(journal, run_id, journal_path)
    except RunMismatchError as exc:
        raise OfflineLabelError(str(exc)) from None
    store = FeedbackStore(run_dir / "feedback")
    try:
        if len(store.pending()) != len(store.pending("preference")):
            raise OfflineLabelError(f"{run_dir} has pending scalar queries; offline "
                                    "labelling handles preference queries only.")
        queries = store.pending_queries("preference")
    finally:
        store.close()
    rows = [(row, qid) for row, qid in enumerate(queries.get("query_id").tolist())
            if qid not in journal]
    if not rows:
        raise OfflineLabelError(f"{run_dir} has no unanswered queries to export.")
    clips = private_dir(folder / "clips")
    renderer = ClipRenderer(env_id, size=clip_size, fps=fps, speed=speed)
    entries = []
    try:
        for row, qid in rows:
            names = [f"q{qid}_0.mp4", f"q{qid}_1.mp4"]
            for name, key in zip(names, ("segment_0", "segment_1"), strict=True):
                renderer.write(queries[row].get(key), clips / name)
            entries.append({"query_id": qid, "clips": [f"clips/{n}" for n in names]})
    finally:
        renderer.close()
    texts = study_texts(env_id)
    manifest = {"format": _FORMAT, "version": _VERSION, "run_id": run_id, "env_id": env_id,
                "participant": _run_participant(run_dir), "exported": now_iso(),
                "choices": list(CHOICES), "instructions": list(texts.instructions),
                "advice": list(texts.advice), "queries": entries}
    tmp = folder / f".{MANIFEST_FILE}.tmp"
    tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(tmp, folder / MANIFEST_FILE)
    return manifest


def read_manifest(folder: str | os.PathLike) -> dict[str, Any]:
    """The manifest of an export folder, checked.

    Raises:
        FileNotFoundError: no ``manifest.json`` (not an export, or an unfinished one).
        OfflineLabelError: the manifest is corrupt or of another format.
    """
    path = Path(folder) / MANIFEST_FILE
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: {folder} is not a finished export "
                                "(run `python -m sdp_torchrl.human.offline export` first).")
    try:
        manifest = json.loads(path.read_text())
        ok = (manifest.get("format") == _FORMAT and manifest.get("version") == _VERSION
              and isinstance(manifest.get("run_id"), str)
              and all(type(q["query_id"]) is int and len(q["clips"]) == 2
                      for q in manifest["queries"]))
    except (ValueError, KeyError, TypeError, AttributeError, RecursionError) as exc:
        raise OfflineLabelError(f"{path} is corrupt ({type(exc).__name__}: {exc}).") from exc
    if not ok:
        raise OfflineLabelError(f"{path} is not an offline labelling export (format "
                                f"{_FORMAT!r} version {_VERSION}).")
    return manifest


def _ask(query: dict[str, Any], number: int, total: int, folder: Path, stdin: IO[str],
         stdout: IO[str], open_clips: bool) -> str | None:
    """One query at the terminal: the chosen choice, or None to stop (``q`` or end of input)."""
    paths = [folder / clip for clip in query["clips"]]
    print(f"\nQuery {number} of {total} (id {query['query_id']})", file=stdout)
    for k, path in enumerate(paths, start=1):
        print(f"  clip {k}: {path}", file=stdout)
    while True:
        if open_clips:
            for path in paths:
                webbrowser.open(path.resolve().as_uri())
        print("  [1] first better  [2] second better  [e] equal  [s] skip  [o] open clips  "
              "[q] quit > ", end="", file=stdout, flush=True)
        line = stdin.readline()
        if not line:
            return None
        key = line.strip().lower()
        if key in ("q", "quit"):
            return None
        if key == "o":
            open_clips = True
            continue
        if key in KEYS:
            return KEYS[key]
        open_clips = False
        print(f"  {key!r} is not an answer.", file=stdout)


def label_folder(folder: str | os.PathLike, *, stdin: IO[str] | None = None,
                 stdout: IO[str] | None = None, open_clips: bool = False) -> int:
    """Asks about every exported query not yet in ``labels.jsonl``, at the terminal.

    Each answer is appended and ``fsync``\\ ed to ``folder/labels.jsonl`` by an
    :class:`~sdp_torchrl.human.AnswerJournal` (the keys and meaning of the run's journal:
    first / second / equal / skip), so stopping (``q``, end of input) and starting again
    asks only the rest.

    Args:
        folder: an export folder (see :func:`export_queries`).
        stdin: where answers are read, one a line (a file of answers scripts the flow).
        stdout: where prompts go.
        open_clips: open each clip in the default viewer when its query is shown.

    Returns:
        How many queries were answered in this call.
    """
    folder = Path(folder)
    stdin, stdout = stdin or sys.stdin, stdout or sys.stdout
    manifest = read_manifest(folder)
    texts = StudyTexts(tuple(manifest["instructions"]), tuple(manifest["advice"]))
    journal = AnswerJournal(folder / LABELS_FILE, run_id=manifest["run_id"])
    todo = [q for q in manifest["queries"] if q["query_id"] not in journal]
    try:
        if todo:
            print("\n".join(("Instructions:", *texts.instructions, "", "Advice:",
                             *texts.advice)), file=stdout)
        for number, query in enumerate(todo, start=len(manifest["queries"]) - len(todo) + 1):
            shown = time.monotonic()
            choice = _ask(query, number, len(manifest["queries"]), folder, stdin, stdout,
                          open_clips)
            if choice is None:
                break
            journal.record(query["query_id"], choice, time_taken_s=time.monotonic() - shown,
                           source="offline", participant=manifest.get("participant"))
        done = sum(q["query_id"] in journal for q in manifest["queries"])
        print(f"\n{done} of {len(manifest['queries'])} queries labelled in "
              f"{folder / LABELS_FILE}.", file=stdout)
        return sum(q["query_id"] in journal for q in todo)
    finally:
        journal.close()


def label_in_browser(folder: str | os.PathLike, *, port: int = 8765,
                     open_browser: bool = False, timeout_s: float | None = None) -> bool:
    """The same labelling page as a live run, served from an export folder on this machine.

    Answers go to ``folder/labels.jsonl``; returns True once every query is answered
    (False on timeout). No practice round: the participant has had it.

    Args:
        folder: an export folder.
        port: TCP port of the page; 0 picks a free one.
        open_browser: open the page in the default browser.
        timeout_s: give up after this long (None: wait).
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    journal = AnswerJournal(folder / LABELS_FILE, run_id=manifest["run_id"])
    texts = StudyTexts(tuple(manifest["instructions"]), tuple(manifest["advice"]))
    server = LabelServer(folder / "clips", journal, texts, manifest["env_id"],
                         participant=manifest.get("participant") or "anonymous", port=port)
    try:
        url = server.start()
        print(f"[offline] labelling page: {url}", flush=True)
        if open_browser:
            webbrowser.open(url)
        server.open_session(1, [(q["query_id"], tuple(Path(c).name for c in q["clips"]))
                                for q in manifest["queries"]])
        return server.wait(timeout=timeout_s)
    finally:
        server.close()
        journal.close()


def _label_problem(record: Any, run_id: str, seen: dict[int, int]) -> str | None:
    """What is wrong with one decoded label line, or None; ``seen`` maps query ids to the
    lines that labelled them before."""
    if not isinstance(record, dict):
        return f"not a label (a JSON {type(record).__name__}, not an object)"
    missing = [key for key in ("query_id", "choice", "time_taken_s") if key not in record]
    if missing:
        return f"not a label (no {', '.join(missing)})"
    qid, choice = record["query_id"], record["choice"]
    if record.get("run_id", run_id) != run_id:
        return f"labelled for another run ({str(record['run_id'])[:12]}...)"
    if type(qid) is not int or not isinstance(choice, str) or choice not in CHOICES:
        return f"query_id must be an integer and choice one of {list(CHOICES)}"
    if record.get("label", CHOICES[choice]) != CHOICES[choice]:
        return f"label {record.get('label')!r} contradicts choice {choice!r}"
    if not is_duration(record["time_taken_s"]):
        return "time_taken_s must be a finite number >= 0"
    for key in ("participant", "wall_time"):  # copied into the run's journal as they are
        if record.get(key) is not None and not isinstance(record[key], str):
            return f"{key} must be a string"
    if qid in seen:
        return f"query {qid} is labelled twice (first on line {seen[qid]})"
    return None


def _read_label_line(raw: bytes, run_id: str, seen: dict[int, int]) -> tuple[Any, str | None]:
    """One line of ``labels.jsonl``: (the record, None) or (None, what is wrong with it)."""
    try:
        line = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return None, f"not UTF-8 text ({exc.reason} at byte {exc.start})"
    try:
        record = json.loads(line)
        problem = _label_problem(record, run_id, seen)
    except RecursionError:  # json and repr give up on deep nesting: a hand-made line
        return None, "not a label (nested too deeply)"
    except ValueError as exc:
        return None, f"not a label ({type(exc).__name__}: {exc})"
    return (None, problem) if problem else (record, None)


def _read_labels(path: Path, run_id: str) -> tuple[list[dict[str, Any]], list[str]]:
    """The label lines of ``path`` and the problems found in them (read-only, strict).

    ``run_id`` is the export's run: a line stamped with another run is a problem. Each
    problem names its line; none raises.
    """
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: label the folder first "
                                "(`python -m sdp_torchrl.human.offline label`).")
    labels, problems, seen = [], [], {}
    for number, raw in enumerate(path.read_bytes().splitlines(), start=1):
        if not raw.strip():
            continue
        record, problem = _read_label_line(raw, run_id, seen)
        if problem is not None:
            problems.append(f"line {number}: {problem}")
        else:
            seen[record["query_id"]] = number
            labels.append(record)
    return labels, problems


def import_labels(folder: str | os.PathLike, run_dir: str | os.PathLike) -> int:
    """Writes an export folder's ``labels.jsonl`` into the run's answer journal.

    All or nothing: every label is checked first, and one problem refuses them all. The
    next resume of the run (re-running its command) hands the labels to training.

    Args:
        folder: the labelled export folder.
        run_dir: the run it was exported from.

    Returns:
        How many labels were imported.

    Raises:
        OfflineLabelError: the manifest is from another run, a line of ``labels.jsonl`` is
            not UTF-8 or not a label, a label names a query the export or the run does not
            hold, repeats a query, or answers one the run has answered already, or the
            run's journal holds another run's answers (the message lists every problem
            and names the file).
        FolderInUseError: the run is live (its labelling page holds the folder).
    """
    folder, run_dir = Path(folder), Path(run_dir)
    manifest = read_manifest(folder)
    run_id = run_fingerprint(run_dir)
    if manifest["run_id"] != run_id:
        raise OfflineLabelError(
            f"{folder / MANIFEST_FILE} was exported from another run (run id "
            f"{manifest['run_id'][:12]}...), not from {run_dir} ({run_id[:12]}...).")
    labels, problems = _read_labels(folder / LABELS_FILE, run_id)
    if not labels and not problems:
        raise OfflineLabelError(f"{folder / LABELS_FILE} holds no labels to import.")
    human = private_dir(run_dir / "human")
    lock = lock_folder(human)
    try:
        try:
            journal = AnswerJournal(human / JOURNAL_FILE, run_id=run_id)
        except RunMismatchError as exc:
            raise OfflineLabelError(str(exc)) from None
        store = FeedbackStore(run_dir / "feedback")
        try:
            exported = {q["query_id"] for q in manifest["queries"]}
            pending = set(store.pending("preference"))
            for record in labels:
                qid = record["query_id"]
                if qid not in exported:
                    problems.append(f"query {qid} is not in this export's manifest")
                elif qid in journal:
                    problems.append(f"query {qid} has an answer in {journal.path} already "
                                    "(given in the browser, or imported before)")
                elif qid not in pending:
                    problems.append(f"query {qid} is answered in the run's feedback store "
                                    "already" if qid < store.num_queries
                                    else f"query {qid} is unknown to the run")
            if problems:
                raise OfflineLabelError(f"refusing to import {folder / LABELS_FILE} into "
                                        f"{run_dir}:\n  " + "\n  ".join(problems))
            for record in labels:
                journal.record(record["query_id"], record["choice"],
                               time_taken_s=float(record["time_taken_s"]), source="offline",
                               participant=record.get("participant"),
                               labelled_at=record.get("wall_time"))
        finally:
            store.close()
            journal.close()
    finally:
        lock.close()
    return len(labels)
