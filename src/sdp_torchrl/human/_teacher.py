"""``HumanTeacher``: a person answers preference queries in a browser while training waits."""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import time
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase

from sdp_torchrl.feedback import ANSWERS_FILE
from sdp_torchrl.human._clips import DEFAULT_FPS, ClipRenderer, write_mp4
from sdp_torchrl.human._journal import (
    AnswerJournal,
    RunMismatchError,
    lock_folder,
    now_iso,
    open_private,
    private_dir,
    run_fingerprint,
)
from sdp_torchrl.human._server import LabelServer, _Item
from sdp_torchrl.human._texts import study_texts
from sdp_torchrl.utils import override_fields

JOURNAL_FILE = "answers.jsonl"
SESSIONS_FILE = "sessions.jsonl"
# The page's secret when none is given: drawn once per run, kept across a resume so that an
# open tab's link keeps working (0600, in the 0700 human folder).
TOKEN_FILE = "token"
# A query's clips carry the run's fingerprint (its first 16 hex digits) beside the store's
# query id: ids restart at 0 in every run, so an id alone cannot tell two runs apart.
_QUERY_CLIP = re.compile(r"^q(\d+)_(?:([0-9a-f]{16})_)?[01]\.mp4$")


def clip_names(query_id: int, run_id: str) -> tuple[str, str]:
    """The file names of query ``query_id``'s two clips in the run ``run_id``."""
    return f"q{query_id}_{run_id[:16]}_0.mp4", f"q{query_id}_{run_id[:16]}_1.mp4"


class SessionAborted(RuntimeError):
    """The labelling server stopped (or timed out) before every query was answered."""


@dataclass(frozen=True)
class HumanTeacherConfig:
    """Settings of a :class:`HumanTeacher` (one doc line each).

    Examples:
        >>> HumanTeacherConfig().fps
        25.0
    """

    participant: str = "anonymous"  # written into every answer line (use a pseudonym)
    host: str = "127.0.0.1"  # bind address; keep it local unless behind a trusted proxy
    port: int = 8765  # TCP port of the page; 0 picks a free one
    token: str | None = None  # the URL's secret; None: drawn once, kept in <folder>/token
    clip_size: int = 256  # frame side in pixels (multiple of 16)
    fps: float = float(DEFAULT_FPS)  # 25: a 50-step segment plays in 2 s, as in the study
    speed: float = 1.0  # playback speed factor on top of fps
    layout: Literal["sequential", "side_by_side"] = "sequential"  # one clip after the other
    practice_pairs: int = 2  # random-action pairs shown before the first real session
    practice_length: int = 50  # steps per practice clip
    instructions_file: str | None = None  # replaces the paper's instructions (one per line)
    advice_file: str | None = None  # replaces the paper's advice (one item per line)
    open_browser: bool = False  # open the page in the default browser on start
    timeout_s: float | None = None  # give up on a session after this long (None: wait)

    def override(self, **changes) -> HumanTeacherConfig:
        """A copy with ``changes`` applied; unknown names raise a clear error."""
        return override_fields(self, "human teacher config", changes)


class HumanTeacher:
    """A preference teacher backed by a person at a browser (the paper's user study).

    :meth:`answer` renders each query's two segments to mp4 clips, shows them on a local
    page (:class:`~sdp_torchrl.human.LabelServer`) and blocks until every query is answered
    or skipped. Each answer is appended and ``fsync``\\ ed to ``<folder>/answers.jsonl`` the
    moment the key is pressed, keyed by the feedback store's query id, so:

    * a crash (of the server or of training) loses no answer: the restarted run re-serves
      the store's pending queries and this teacher shows only those without a journal line;
    * a double key press or a replayed request is refused (409), never counted twice;
    * one teacher at a time holds the folder (``teacher.lock``), so an offline import
      (:mod:`sdp_torchrl.human.offline`) never writes to a journal a live page writes to;
    * journal lines and clip files carry the run's fingerprint
      (:func:`~sdp_torchrl.human.run_fingerprint` of ``run_dir``), and a folder holding
      another run's answers or clips is refused (:class:`RunMismatchError`), so a new run
      never takes an old run's answers for its own queries of the same ids.

    The folder is made readable by its owner only (0700; its files 0600): it holds the
    participant's answers and the page's log. So is the run's ``feedback/`` folder and its
    ``answers.jsonl``, which the store fills with the same labels. Without a configured
    token the page's token is drawn once and kept in ``<folder>/token``: a restarted run
    serves the same URL, and a tab left open goes on working.

    The page shows where the participant is: the query's place in its session (queries
    answered before a restart count), the session of the run (of about
    ``ceil(budget / per_session)``; skips add sessions), the labels of the budget, and
    between sessions roughly how long until the next one (the last wait between sessions).
    Once the budget is spent in the study's last run it shows a final screen.

    The queries must carry ``"query_id"`` (the ids :meth:`FeedbackStore.add_queries`
    returned; :meth:`FeedbackStore.pending_queries` adds them). The returned answers hold
    ``label`` (1 = segment_1 preferred), ``mask`` (False = skipped) and ``time_taken_s``
    per query. Every session's length and mean time per query are appended to
    ``<folder>/sessions.jsonl`` and kept in :attr:`last_session`.

    Clips are rendered from the segments' ``"physics_state"`` if present, else from the
    observation (exact for cartpole-swingup and pendulum-swingup; see
    :func:`~sdp_torchrl.human.physics_states`). Before the first real session the
    participant does a practice round on random-action clips, whose answers are discarded.

    Args:
        folder: where clips, the journal and logs live (e.g. ``<run_dir>/human``).
        env_id: the task being labelled (renders clips, picks the instructions).
        config: the settings; defaults to :class:`HumanTeacherConfig`.
        run_dir: the run whose ``feedback/`` store the queries come from; ``folder``'s
            parent if None.
        budget: the run's label budget (``fb.queries.budget``), shown as progress; None
            shows none.
        per_session: queries per session (``fb.queries.per_session``), for the count of
            sessions.
        server: a running page to serve this run on (a study's, which keeps one socket for
            all its runs); :meth:`close` then only detaches the run from it. None: the
            teacher serves its own on ``config.host`` / ``config.port``.

    Examples:
        >>> import tempfile
        >>> teacher = HumanTeacher(tempfile.mkdtemp(), "dmc:cartpole-swingup",
        ...                        HumanTeacherConfig(port=0, participant="p01"))
        >>> teacher.kind, teacher.name
        ('preference', 'human:p01')
        >>> teacher.close()
    """

    kind: Literal["preference", "scalar"] = "preference"

    def __init__(self, folder: str | os.PathLike, env_id: str,
                 config: HumanTeacherConfig | None = None, *,
                 run_dir: str | os.PathLike | None = None, budget: int | None = None,
                 per_session: int | None = None, server: LabelServer | None = None) -> None:
        self.config = config or HumanTeacherConfig()
        self.folder = private_dir(folder)
        self.run_dir = Path(run_dir) if run_dir is not None else self.folder.parent
        self.env_id = env_id
        self.name = f"human:{self.config.participant}"
        self.budget, self.per_session = budget, per_session
        # One writer per journal: an offline import refuses while this lock is held.
        self._folder_lock = lock_folder(self.folder)
        self.journal = AnswerJournal(self.folder / JOURNAL_FILE)
        self._private_store()
        self.renderer = ClipRenderer(env_id, size=self.config.clip_size, fps=self.config.fps,
                                     speed=self.config.speed)
        texts = study_texts(env_id, instructions_file=self.config.instructions_file,
                            advice_file=self.config.advice_file)
        self._own_server = server is None
        if server is None:
            server = LabelServer(
                self.folder / "clips", self.journal, texts, env_id,
                participant=self.config.participant, host=self.config.host,
                port=self.config.port, token=self.config.token or self._kept_token(),
                layout=self.config.layout, practice_done_file=self.folder / "practice_done.json")
        else:
            server.attach(self.folder / "clips", self.journal, texts=texts,
                          participant=self.config.participant, layout=self.config.layout,
                          practice_done_file=self.folder / "practice_done.json")
        self.server = server
        self._started = False
        self.last_session: dict[str, float] = {}

    def _kept_token(self) -> str:
        """The run's page token from :data:`TOKEN_FILE`, drawn and written first if missing."""
        path = self.folder / TOKEN_FILE
        if path.exists():
            token = path.read_text(encoding="utf-8").strip()
            if token:
                return token
        token = secrets.token_urlsafe(18)
        tmp = path.with_name(f".{TOKEN_FILE}.tmp")
        with open_private(tmp, "w", encoding="utf-8") as handle:
            handle.write(token + "\n")
        os.replace(tmp, path)
        return token

    def _private_store(self) -> None:
        """Makes the run's feedback folder and its answers file its owner's only.

        The store writes the participant's labels there too, with the process's default
        modes; an answers file created here first (0600) keeps its mode.
        """
        feedback = private_dir(self.run_dir / "feedback")
        with open_private(feedback / ANSWERS_FILE, "a"):
            pass

    @property
    def run_id(self) -> str | None:
        """The run's fingerprint, once the first session has found the run's first query.

        (A property, not an attribute: the trainer's checkpoint restores a teacher's plain
        attributes, and a restored id would skip the checks of :meth:`_bind_run`.)
        """
        return self.journal.run_id

    @property
    def url(self) -> str:
        """The page's address, secret token included."""
        return self.server.url

    def start(self) -> str:
        """Renders the practice clips (once), starts the server, prints and returns the URL.

        :meth:`answer` calls it; call it earlier so the participant can read the
        instructions and practise while training starts.
        """
        self._check_folder()
        if self._started:
            return self.server.url
        if self.config.practice_pairs > 0 and not self.server.practice_done:
            self.server.practice = []
            states = self.renderer.random_segments(2 * self.config.practice_pairs,
                                                   self.config.practice_length)
            for k in range(self.config.practice_pairs):
                names = (f"practice{k}_0.mp4", f"practice{k}_1.mp4")
                for name, state in zip(names, states[2 * k:2 * k + 2], strict=True):
                    write_mp4(self.server.clips_dir / name, self.renderer.render_states(state),
                              fps=self.renderer.fps)
                self.server.practice.append(_Item(f"p{k}", names))
        opened = self.server.running  # a study's page: its tab is open already
        url = self.server.start()
        self._started = True
        print(f"[human] labelling page for {self.config.participant}: {url}", flush=True)
        if self.config.open_browser and not opened:
            webbrowser.open(url)
        return url

    def _logged_sessions(self) -> list[int]:
        """The session numbers of ``sessions.jsonl``'s lines, in order."""
        path = self.folder / SESSIONS_FILE
        if not path.exists():
            return []
        return [int(json.loads(line)["session"]) for line in path.read_text().splitlines()
                if line.strip()]

    def _session_number(self, queries: TensorDictBase) -> int:
        """The trainer's number for this session (its ``session`` field, the store's
        numbering, also after a resume); without one, one past the sessions logged."""
        if "session" in queries.keys():
            return int(queries.get("session").reshape(-1)[0])
        return 1 + len(self._logged_sessions())

    def _check_folder(self) -> None:
        """Refuses a folder of another run at start, before the random steps and exploration.

        A run that has persisted queries is bound now (:meth:`_bind_run`); a fresh one (no
        query yet) must find no answer and no query clip in the folder: those belong to
        some other run.

        Raises:
            RunMismatchError: the folder holds another run's answers or clips.
        """
        if self.run_id is not None:
            return
        if list((self.run_dir / "feedback" / "queries").glob("*.pt")):
            self._bind_run()
            return
        # No query yet: any answer or query clip here is another run's.
        answered = sorted(AnswerJournal.read(self.journal.path))
        if answered:
            shown = ", ".join(map(str, answered[:5])) + (", ..." if len(answered) > 5 else "")
            raise RunMismatchError(
                f"{self.journal.path} holds answers to queries {shown} of another run, and "
                f"this run ({self.run_dir}) has asked nothing yet. If the feedback store was "
                f"moved away to start afresh, move {self.folder} away too; to resume the "
                "other run, put its feedback store back.")
        foreign = sorted(p.name for p in self.server.clips_dir.glob("q*.mp4")
                         if _QUERY_CLIP.match(p.name))
        if foreign:
            raise RunMismatchError(
                f"{self.server.clips_dir} holds clips of another run ({', '.join(foreign[:4])}"
                f"{', ...' if len(foreign) > 4 else ''}), and this run has asked nothing yet. "
                f"If the feedback store was moved away to start afresh, move {self.folder} "
                "away too.")

    def _bind_run(self) -> str:
        """The run's fingerprint; checks that the journal and the clips are this run's.

        Raises:
            FileNotFoundError: :attr:`run_dir` holds no persisted query.
            RunMismatchError: the folder holds another run's answers or clips.
        """
        if self.run_id is not None:
            return self.run_id
        try:
            found = run_fingerprint(self.run_dir)
        except FileNotFoundError as exc:
            raise FileNotFoundError(
                f"HumanTeacher answers the queries of the feedback store in {self.run_dir} "
                f"(pass run_dir= if it lives elsewhere): {exc}") from None
        self.journal.bind_run(found)  # the answers first: they matter most
        foreign = sorted(path.name for path in self.server.clips_dir.glob("q*.mp4")
                         if (m := _QUERY_CLIP.match(path.name)) and m.group(2) != found[:16])
        if foreign:
            self.journal.run_id = None  # still unbound: the next session checks again
            raise RunMismatchError(
                f"{self.server.clips_dir} holds clips of another run ({', '.join(foreign[:4])}"
                f"{', ...' if len(foreign) > 4 else ''}), not of this run ({found[:16]}...). "
                f"If the feedback store was moved away to start afresh, move {self.folder} "
                "away too.")
        return found

    def _render(self, queries: TensorDictBase, ids: list[int]) -> list[tuple[int, tuple[str, str]]]:
        """Renders the clips of the unanswered queries; returns every query's (id, clips),
        the answered ones too (the page counts them: a query's place in its session)."""
        run_id = self._bind_run()
        todo = [(row, qid) for row, qid in enumerate(ids) if qid not in self.journal]
        for done, (row, qid) in enumerate(todo):
            self.server.preparing = (done, len(todo))
            for name, key in zip(clip_names(qid, run_id), ("segment_0", "segment_1"),
                                 strict=True):
                path = self.server.clips_dir / name
                if not path.exists():  # rendered before a restart: reuse
                    self.renderer.write(queries[row].get(key), path)
        return [(qid, clip_names(qid, run_id)) for qid in ids]

    def _progress(self, number: int) -> dict[str, int] | None:
        """The page's overall progress at the opening of session ``number``."""
        if self.budget is None:
            return None
        per = self.per_session or self.budget
        # The sessions held, plus those the labels still due need (a skip adds one).
        left = max(self.budget - self.journal.labels, 0)
        return {"session": number, "sessions": number - 1 + max(math.ceil(left / per), 1),
                "budget": self.budget}

    def _last_wait_s(self) -> float | None:
        """The last wait between two sessions (from ``sessions.jsonl``): the guess of the
        next one shown on the page; None before two sessions have been timed."""
        path = self.folder / SESSIONS_FILE
        if not path.exists():
            return None
        times = []
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                record = json.loads(line)
                times.append((float(record["opened_unix"]), float(record["closed_unix"])))
            except (ValueError, KeyError, TypeError):
                continue  # a line of an older version, without the times
        if len(times) < 2:
            return None
        (_, closed), (opened, _) = times[-2], times[-1]
        return max(opened - closed, 0.0)

    def answer(self, queries: TensorDictBase) -> TensorDict:
        """Asks the participant about every query that has no answer yet; blocks until done.

        Args:
            queries: a preference batch ``[B]`` with ``segment_0``, ``segment_1``, an int64
                ``query_id`` and, from the trainer, an int64 ``session`` (the store's session
                number, shown on the page and logged in ``sessions.jsonl``).

        Returns:
            A ``[B]`` TensorDict with float32 ``label``, bool ``mask`` and float32
            ``time_taken_s``, in the batch's order.

        Raises:
            KeyError: the queries carry no ``query_id``.
            SessionAborted: the server was closed or ``timeout_s`` passed first.
            RunMismatchError: the folder holds answers or clips of another run.
        """
        if "query_id" not in queries.keys():
            raise KeyError("HumanTeacher needs the store's 'query_id' with each query, so that "
                           "an answer survives a crash; pass FeedbackStore ids.")
        ids = [int(i) for i in queries.get("query_id").reshape(-1).tolist()]
        number = self._session_number(queries)
        started = time.time()
        self.start()
        todo = {qid for qid in ids if qid not in self.journal}
        items = self._render(queries, ids) if todo else []
        rendered = first_shown = time.time()
        if todo:
            print(f"[human] session {number}: {len(todo)} queries waiting at {self.url}",
                  flush=True)
            self.server.progress = self._progress(number)
            self.server.open_session(number, items)
            finished = self.server.wait(timeout=self.config.timeout_s)
            times = self.server.end_session()
            first_shown = times["first_shown"] or rendered
            if not finished:
                raise SessionAborted(
                    f"session {number} stopped with {sum(i not in self.journal for i in ids)} "
                    f"of {len(ids)} queries unanswered; they are served again on resume.")
        records = [self.journal.get(i) for i in ids]
        out = TensorDict({
            "label": torch.tensor([0.0 if r["skipped"] else r["label"] for r in records]),
            "mask": torch.tensor([not r["skipped"] for r in records]),
            "time_taken_s": torch.tensor([r["time_taken_s"] for r in records]),
        }, batch_size=[len(ids)])
        asked = [r for r in records if r["query_id"] in todo]
        closed = time.time()
        self.last_session = {
            "session": number, "queries": len(ids), "asked": len(asked),
            "skipped": sum(r["skipped"] for r in asked),
            # The participant's time: from the session's first clip shown, not its opening.
            "render_time_s": rendered - started, "session_time_s": closed - first_shown,
            "mean_query_time_s": (sum(r["time_taken_s"] for r in asked) / len(asked)
                                  if asked else 0.0),
        }
        # A session resumed with every answer already journalled asks nothing, but it was
        # held: it gets its line too (once).
        if todo or number not in self._logged_sessions():
            with open_private(self.folder / SESSIONS_FILE, "a", encoding="utf-8") as handle:
                handle.write(json.dumps({**self.last_session, "participant":
                                         self.config.participant, "wall_time": now_iso(),
                                         "opened_unix": started, "closed_unix": closed}) + "\n")
            # Between sessions the page shows roughly how long the next wait is.
            self.server.next_session_at = (None if (wait := self._last_wait_s()) is None
                                           else time.time() + wait)
            print(f"[human] session {number} done in {self.last_session['session_time_s']:.0f} s "
                  f"({self.last_session['mean_query_time_s']:.1f} s a query)", flush=True)
        return out

    def observe_returns(self, mean_return: float, episode_length: int) -> None:
        """A person needs no return statistics; ignored (part of the Teacher protocol)."""

    def state_dict(self) -> dict:
        """``{}``: every answer is in the journal and the store, already on disk."""
        return {}

    def load_state_dict(self, state: dict) -> None:
        """Nothing to restore (see :meth:`state_dict`)."""

    def finish(self) -> None:
        """Says on the page that the run asks nothing more (it ended); see :meth:`close`."""
        self.server.run_done = True

    def close(self) -> None:
        """Stops the server (or, on a study's page, detaches the run from it) and frees the
        renderer (answers are on disk already)."""
        if self._own_server:
            self.server.close()
        elif self.server.journal is self.journal:
            self.server.detach()
        self.renderer.close()
        self.journal.close()
        self._folder_lock.close()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(env_id={self.env_id!r}, folder={str(self.folder)!r}, "
                f"answered={len(self.journal)})")

