"""Learned rewards: the reward ensemble r̂(s, a) and the losses that train it."""

from __future__ import annotations

from sdp_torchrl.rewards._losses import BradleyTerryLoss, PretrainMSELoss, RatingMSELoss
from sdp_torchrl.rewards._model import RewardEnsemble

__all__ = ["BradleyTerryLoss", "PretrainMSELoss", "RatingMSELoss", "RewardEnsemble"]
