"""Fixtures for the human-teacher tests: tiny clips, a store with queries, a real browser."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import HumanTeacher, HumanTeacherConfig

ENV_ID = "dmc:cartpole-swingup"
# 5 frames of 64x64: enough to decode in a browser, fast to render and encode.
TINY = HumanTeacherConfig(port=0, clip_size=64, practice_pairs=1, practice_length=5,
                          participant="p01", timeout_s=60)


# A run of the pebble recipe's `human` config in seconds: 2 sessions of 1 query, 64 px clips.
TINY_RUN = ["fb.schedule.learning_steps=150", "fb.schedule.random_steps=100", "fb.schedule.unsup_steps=50",
            "fb.schedule.agent_update_steps=50", "fb.schedule.feedback_frequency=100",
            "fb.queries.per_session=1", "fb.queries.budget=2", "fb.queries.segment_length=5",
            "fb.queries.pool_episodes=1", "fb.sdp.pretrain_max_epochs=1",
            "fb.reward_model.max_epochs=2", "fb.reward_model.hidden_sizes=[16]",
            "fb.reward_model.num_members=1", "fb.schedule.reset_updates=2",
            "sac.hidden_sizes=[16,16]", "sac.batch_size=16", "eval_every=300", "eval_episodes=1",
            "wandb.mode=disabled", "progress=false", "plot=false", "threads=1", "device=cpu",
            "human.clip_size=64", "human.timeout_s=120"]


def free_port() -> int:
    """A TCP port nobody listens on now (a study's runs share one fixed port)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def make_queries(n: int, length: int = 5, seed: int = 0) -> TensorDict:
    """Preference queries shaped like ``QueryPool.sample_pairs`` (cartpole observations)."""
    g = torch.Generator().manual_seed(seed)

    def segment() -> TensorDict:
        return TensorDict({"observation": torch.randn(n, length, 5, generator=g),
                           "action": torch.rand(n, length, 1, generator=g) * 2 - 1,
                           "reward": torch.rand(n, length, 1, generator=g)}, [n, length])

    return TensorDict({"segment_0": segment(), "segment_1": segment()}, [n])


@pytest.fixture
def store_with_queries(tmp_path):
    """A feedback store holding 3 queries of session 1; returns (store, queries with ids)."""
    store = FeedbackStore(tmp_path / "feedback")
    queries = make_queries(3)
    ids = store.add_queries(queries, env_step=1000, session=1, kind="preference")
    yield store, queries.set("query_id", torch.tensor(ids))
    store.close()


@pytest.fixture
def teacher_factory(tmp_path):
    """Builds HumanTeachers on ``tmp_path/human`` and closes them after the test."""
    made = []

    def build(*, budget=None, per_session=None, **changes) -> HumanTeacher:
        teacher = HumanTeacher(tmp_path / "human", ENV_ID, TINY.override(**changes),
                               budget=budget, per_session=per_session)
        made.append(teacher)
        return teacher

    yield build
    for teacher in made:
        teacher.close()


class Participant:
    """Answers the page's queries in a thread, as a person would; ``stop_after`` answers
    in, it closes the server instead (the run dies mid-session)."""

    def __init__(self, teacher: HumanTeacher, choice: str, stop_after: int | None = None):
        self.teacher, self.choice, self.stop_after = teacher, choice, stop_after
        self.shown: list[list[int]] = []  # the unanswered query ids of each session
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        server, answered, seen = self.teacher.server, 0, set()
        while not self._stop.is_set():
            state = server.state()
            todo = [q["id"] for q in state["queries"] if not q["answered"]]
            if state["phase"] != "labelling" or not todo or state["session"] in seen:
                time.sleep(0.01)
                continue
            seen.add(state["session"])
            self.shown.append(todo)
            for qid in todo:
                if answered == self.stop_after:
                    server.close()
                    return
                assert server.answer({"query_id": qid, "choice": self.choice})[0] == 200
                answered += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10)


def _chromium() -> str | None:
    for candidate in (os.environ.get("SDP_CHROMIUM"), shutil.which("chromium"),
                      "/usr/bin/chromium", shutil.which("chromium-browser")):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="session")
def browser():
    """A headless Debian chromium driven by Playwright (its own download is not used)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed: pip install -e '.[dev]'")
    path = _chromium()
    if path is None:
        pytest.skip("no chromium executable found (apt-get install chromium, or set "
                    "SDP_CHROMIUM=/path/to/chromium); .ci/run installs it")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=path, headless=True)
        yield browser
        browser.close()
