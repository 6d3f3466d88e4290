"""The shared human-in-the-loop loop that every recipe calls."""

from sdp_torchrl.loop._config import (
    FeedbackConfig,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
    feedback_preset,
)
from sdp_torchrl.loop._fairness import ARMS, FAIRNESS, PHASES, Destination, destination
from sdp_torchrl.loop._kinds import FEEDBACK_KINDS, FeedbackKind, feedback_kind
from sdp_torchrl.loop._parts import TrainerParts, build_parts, check_teacher
from sdp_torchrl.loop._reward_training import fit_reward_model
from sdp_torchrl.loop._trainer import HumanInTheLoopTrainer

__all__ = [
    "ARMS", "FAIRNESS", "FEEDBACK_KINDS", "PHASES", "Destination", "FeedbackConfig", "FeedbackKind",
    "HumanInTheLoopTrainer", "QueryConfig", "RewardModelConfig", "SDPConfig", "ScheduleConfig",
    "TrainerParts", "build_parts", "check_teacher", "destination", "feedback_kind",
    "feedback_preset", "fit_reward_model",
]
