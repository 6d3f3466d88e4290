"""Prior data for SDP: sub-optimal transitions, their on-disk format and pseudo-labels."""

from sdp_torchrl.data._suboptimal import (
    LEARNED_REWARD_KEY,
    REQUIRED_KEYS,
    TRAJ_KEY,
    DatasetCorruptError,
    DatasetMismatchError,
    SuboptimalDataset,
    check_compatible,
    collect_suboptimal,
    fake_transitions,
    load_policy,
    pseudo_label,
    save_policy,
)

__all__ = [
    "LEARNED_REWARD_KEY",
    "REQUIRED_KEYS",
    "TRAJ_KEY",
    "DatasetCorruptError",
    "DatasetMismatchError",
    "SuboptimalDataset",
    "check_compatible",
    "collect_suboptimal",
    "fake_transitions",
    "load_policy",
    "pseudo_label",
    "save_policy",
]
