"""Fixtures for the human-teacher tests: tiny clips, a store with queries, a real browser."""

from __future__ import annotations

import os
import shutil

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import HumanTeacher, HumanTeacherConfig

ENV_ID = "dmc:cartpole-swingup"
# 5 frames of 64x64: enough to decode in a browser, fast to render and encode.
TINY = HumanTeacherConfig(port=0, clip_size=64, practice_pairs=1, practice_length=5,
                          participant="p01", timeout_s=60)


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

    def build(**changes) -> HumanTeacher:
        teacher = HumanTeacher(tmp_path / "human", ENV_ID, TINY.override(**changes))
        made.append(teacher)
        return teacher

    yield build
    for teacher in made:
        teacher.close()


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
