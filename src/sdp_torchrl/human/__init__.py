"""Human teachers: clips of query segments, a local labelling page, crash-safe answers.

Implements the interface of the paper's user study (Appendix, Human Subject Study
Details): instructions and advice, a practice round, two clips shown one after the other,
keyboard answers.
"""

from __future__ import annotations

from sdp_torchrl.human._clips import (
    DEFAULT_FPS,
    PHYSICS_KEY,
    ClipRenderer,
    RecordPhysicsState,
    physics_states,
    write_mp4,
)
from sdp_torchrl.human._journal import CHOICES, AlreadyAnsweredError, AnswerJournal
from sdp_torchrl.human._server import LabelServer
from sdp_torchrl.human._teacher import HumanTeacher, HumanTeacherConfig, SessionAborted
from sdp_torchrl.human._texts import StudyTexts, study_texts

__all__ = [
    "CHOICES",
    "DEFAULT_FPS",
    "PHYSICS_KEY",
    "AlreadyAnsweredError",
    "AnswerJournal",
    "ClipRenderer",
    "HumanTeacher",
    "HumanTeacherConfig",
    "LabelServer",
    "RecordPhysicsState",
    "SessionAborted",
    "StudyTexts",
    "physics_states",
    "study_texts",
    "write_mp4",
]
