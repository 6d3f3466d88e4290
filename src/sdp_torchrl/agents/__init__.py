"""SAC, the RL algorithm under every method of the paper."""

from sdp_torchrl.agents._config import SACConfig
from sdp_torchrl.agents._presets import EXPERIMENTS, SCALES, sac_preset
from sdp_torchrl.agents._sac import BoundedNormalParams, SACAgent, adam, make_actor, make_qvalue

__all__ = [
    "EXPERIMENTS",
    "SCALES",
    "BoundedNormalParams",
    "SACAgent",
    "SACConfig",
    "adam",
    "make_actor",
    "make_qvalue",
    "sac_preset",
]
