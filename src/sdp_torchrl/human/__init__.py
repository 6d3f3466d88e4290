"""Human teachers: clips of query segments, a local labelling page, crash-safe answers.

Implements the interface of the paper's user study (Appendix, Human Subject Study
Details): instructions and advice, a practice round, two clips shown one after the other,
keyboard answers; the study's design (each participant labels an SDP + PEBBLE run and a
PEBBLE run, in an order drawn per participant), the demographic survey after it, and
offline labelling (export, label elsewhere, import; :mod:`sdp_torchrl.human.offline`).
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
from sdp_torchrl.human._form import ParticipantForm
from sdp_torchrl.human._journal import (
    CHOICES,
    AlreadyAnsweredError,
    AnswerJournal,
    FolderInUseError,
    RunMismatchError,
    run_fingerprint,
)
from sdp_torchrl.human._offline import (
    OfflineLabelError,
    export_queries,
    import_labels,
    label_folder,
    label_in_browser,
    read_manifest,
)
from sdp_torchrl.human._server import LabelServer
from sdp_torchrl.human._study import (
    ARMS,
    PARTICIPANT_FILE,
    RUN_NAMES,
    STUDY_FILE,
    StudyPlan,
    arm_order,
)
from sdp_torchrl.human._survey import (
    FIELDS,
    MULTI_FIELDS,
    PREFER_NOT,
    cs_background,
    validate_form,
)
from sdp_torchrl.human._teacher import HumanTeacher, HumanTeacherConfig, SessionAborted
from sdp_torchrl.human._texts import StudyTexts, study_texts

__all__ = [
    "ARMS",
    "CHOICES",
    "DEFAULT_FPS",
    "FIELDS",
    "PHYSICS_KEY",
    "AlreadyAnsweredError",
    "AnswerJournal",
    "ClipRenderer",
    "FolderInUseError",
    "HumanTeacher",
    "HumanTeacherConfig",
    "LabelServer",
    "MULTI_FIELDS",
    "OfflineLabelError",
    "PARTICIPANT_FILE",
    "PREFER_NOT",
    "ParticipantForm",
    "RUN_NAMES",
    "RecordPhysicsState",
    "RunMismatchError",
    "STUDY_FILE",
    "SessionAborted",
    "StudyPlan",
    "StudyTexts",
    "arm_order",
    "cs_background",
    "export_queries",
    "import_labels",
    "label_folder",
    "label_in_browser",
    "physics_states",
    "read_manifest",
    "run_fingerprint",
    "study_texts",
    "validate_form",
    "write_mp4",
]
