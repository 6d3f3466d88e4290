"""The methods built on the shared loop: each holds only what it adds to it.

``method=`` in the recipes picks one: ``pebble`` (PEBBLE / R-PEBBLE), ``rune``, ``surf``,
``mrn`` (preferences) and ``deep_tamer`` (scalar feedback). Each runs with or without SDP.
"""

from sdp_torchrl.methods._deep_tamer import (
    DeepTAMERConfig,
    DeepTAMERTrainer,
    GreedyRewardAgent,
    QValueTeacher,
    deep_tamer_feedback,
    load_sac_agent,
)
from sdp_torchrl.methods._mrn import MRNConfig, MRNTrainer, meta_update, mrn_preset
from sdp_torchrl.methods._registry import (
    METHODS,
    MethodSpec,
    get_method,
    make_trainer,
    method_config,
    method_feedback_config,
    method_title,
)
from sdp_torchrl.methods._rune import RUNEConfig, RUNETrainer, add_rune_bonus, rune_beta
from sdp_torchrl.methods._surf import SURFConfig, SURFLoss, SURFTrainer, temporal_crop

__all__ = [
    "METHODS",
    "DeepTAMERConfig",
    "DeepTAMERTrainer",
    "GreedyRewardAgent",
    "MRNConfig",
    "MRNTrainer",
    "MethodSpec",
    "QValueTeacher",
    "SURFConfig",
    "SURFLoss",
    "SURFTrainer",
    "RUNEConfig",
    "RUNETrainer",
    "add_rune_bonus",
    "deep_tamer_feedback",
    "get_method",
    "load_sac_agent",
    "make_trainer",
    "meta_update",
    "method_config",
    "method_feedback_config",
    "method_title",
    "mrn_preset",
    "rune_beta",
    "temporal_crop",
]
