"""The shared human-in-the-loop loop that every recipe calls."""

from sdp_torchrl.loop._config import FeedbackConfig, feedback_preset
from sdp_torchrl.loop._fairness import FAIRNESS, PHASES, Destination, destination
from sdp_torchrl.loop._reward_training import fit_reward_model
from sdp_torchrl.loop._trainer import HumanInTheLoopTrainer

__all__ = ["FAIRNESS", "PHASES", "Destination", "FeedbackConfig", "HumanInTheLoopTrainer", "destination",
           "feedback_preset", "fit_reward_model"]
