"""``HumanTeacher``: a person answers preference queries in a browser while training waits."""

from __future__ import annotations

import json
import os
import re
import time
import webbrowser
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase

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
    token: str | None = None  # the URL's secret; a fresh random one if None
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
    participant's answers and the page's log.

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
                 run_dir: str | os.PathLike | None = None) -> None:
        self.config = config or HumanTeacherConfig()
        self.folder = private_dir(folder)
        self.run_dir = Path(run_dir) if run_dir is not None else self.folder.parent
        self.env_id = env_id
        self.name = f"human:{self.config.participant}"
        # One writer per journal: an offline import refuses while this lock is held.
        self._folder_lock = lock_folder(self.folder)
        self.journal = AnswerJournal(self.folder / JOURNAL_FILE)
        self.renderer = ClipRenderer(env_id, size=self.config.clip_size, fps=self.config.fps,
                                     speed=self.config.speed)
        texts = study_texts(env_id, instructions_file=self.config.instructions_file,
                            advice_file=self.config.advice_file)
        self.server = LabelServer(
            self.folder / "clips", self.journal, texts, env_id,
            participant=self.config.participant, host=self.config.host, port=self.config.port,
            token=self.config.token, layout=self.config.layout,
            practice_done_file=self.folder / "practice_done.json")
        self.last_session: dict[str, float] = {}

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
        if self.server.running:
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
        url = self.server.start()
        print(f"[human] labelling page for {self.config.participant}: {url}", flush=True)
        if self.config.open_browser:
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
        run_id = self._bind_run()
        todo = [(row, qid) for row, qid in enumerate(ids) if qid not in self.journal]
        items = []
        for done, (row, qid) in enumerate(todo):
            self.server.preparing = (done, len(todo))
            names = clip_names(qid, run_id)
            for name, key in zip(names, ("segment_0", "segment_1"), strict=True):
                path = self.server.clips_dir / name
                if not path.exists():  # rendered before a restart: reuse
                    self.renderer.write(queries[row].get(key), path)
            items.append((qid, names))
        return items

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
        items = self._render(queries, ids)
        rendered = time.time()
        if items:
            print(f"[human] session {number}: {len(items)} queries waiting at {self.url}",
                  flush=True)
            self.server.open_session(number, items)
            finished = self.server.wait(timeout=self.config.timeout_s)
            self.server.end_session()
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
        asked = [r for r in records if r["query_id"] in {qid for qid, _ in items}]
        self.last_session = {
            "session": number, "queries": len(ids), "asked": len(asked),
            "skipped": sum(r["skipped"] for r in asked),
            "render_time_s": rendered - started, "session_time_s": time.time() - rendered,
            "mean_query_time_s": (sum(r["time_taken_s"] for r in asked) / len(asked)
                                  if asked else 0.0),
        }
        # A session resumed with every answer already journalled asks nothing, but it was
        # held: it gets its line too (once).
        if items or number not in self._logged_sessions():
            with open_private(self.folder / SESSIONS_FILE, "a", encoding="utf-8") as handle:
                handle.write(json.dumps({**self.last_session, "participant":
                                         self.config.participant, "wall_time": now_iso()}) + "\n")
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

    def close(self) -> None:
        """Stops the server and frees the renderer (answers are on disk already)."""
        self.server.close()
        self.renderer.close()
        self.journal.close()
        self._folder_lock.close()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(env_id={self.env_id!r}, folder={str(self.folder)!r}, "
                f"answered={len(self.journal)})")

