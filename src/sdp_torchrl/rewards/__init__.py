"""Learned rewards: the reward ensemble r̂(s, a), the losses that train it, and relabelling."""

from __future__ import annotations

from sdp_torchrl.rewards._losses import BradleyTerryLoss, PretrainMSELoss, RatingMSELoss
from sdp_torchrl.rewards._model import RewardEnsemble
from sdp_torchrl.rewards._transforms import (
    LEARNED_REWARD,
    LEARNED_REWARD_STD,
    LearnedReward,
    predict_reward,
    relabel_buffer_,
)

__all__ = [
    "LEARNED_REWARD",
    "LEARNED_REWARD_STD",
    "BradleyTerryLoss",
    "LearnedReward",
    "PretrainMSELoss",
    "RatingMSELoss",
    "RewardEnsemble",
    "predict_reward",
    "relabel_buffer_",
]
