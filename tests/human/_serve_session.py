"""Serves a store's pending queries with a HumanTeacher (the crash test kills this process)."""

from __future__ import annotations

import sys
from pathlib import Path

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import HumanTeacher
from tests.human.conftest import ENV_ID, TINY

if __name__ == "__main__":
    run = Path(sys.argv[1])
    store = FeedbackStore(run / "feedback")
    teacher = HumanTeacher(run / "human", ENV_ID, TINY)
    url = teacher.start()
    (run / "url.txt").write_text(url)
    queries = store.pending_queries("preference")
    answers = teacher.answer(queries)
    store.record_batch(queries.get("query_id").tolist(), answers, teacher=teacher.name,
                       time_taken_s=0.0)
