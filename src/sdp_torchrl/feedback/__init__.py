"""Feedback: the query pool, query selection, teachers, and the crash-safe feedback store."""

from __future__ import annotations

from sdp_torchrl.feedback._pool import PEBBLE_POOL_EPISODES, QueryPool, dump_pool, load_pool
from sdp_torchrl.feedback._queries import (
    PREFERENCE_SCHEMES,
    SCALAR_SCHEMES,
    candidate_pool_size,
    preference_query_scores,
    scalar_query_scores,
    select_preference_queries,
    select_scalar_queries,
)
from sdp_torchrl.feedback._store import (
    ANSWERS_FILE,
    DuplicateAnswerError,
    FeedbackStore,
    FeedbackStoreCorruptError,
)
from sdp_torchrl.feedback._teachers import (
    TEACHER_PRESETS,
    ScriptedPreferenceTeacher,
    ScriptedScalarTeacher,
    Teacher,
    make_teacher,
)

__all__ = [
    "ANSWERS_FILE",
    "PEBBLE_POOL_EPISODES",
    "DuplicateAnswerError",
    "FeedbackStore",
    "FeedbackStoreCorruptError",
    "QueryPool",
    "PREFERENCE_SCHEMES",
    "SCALAR_SCHEMES",
    "TEACHER_PRESETS",
    "ScriptedPreferenceTeacher",
    "ScriptedScalarTeacher",
    "Teacher",
    "candidate_pool_size",
    "dump_pool",
    "load_pool",
    "make_teacher",
    "preference_query_scores",
    "scalar_query_scores",
    "select_preference_queries",
    "select_scalar_queries",
]
