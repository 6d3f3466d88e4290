"""Prior data for SDP: sub-optimal transitions, their on-disk format and pseudo-labels, and
the agent's replay buffer that starts with them."""

from sdp_torchrl.data._buffers import (
    MEMMAP_ABOVE,
    PRIOR_KEY,
    AgentReplayBuffer,
    KeepPrefixWriter,
    make_agent_buffer,
)
from sdp_torchrl.data._policy import export_policy, load_policy, save_policy
from sdp_torchrl.data._suboptimal import (
    LEARNED_REWARD_KEY,
    REQUIRED_KEYS,
    TRAJ_KEY,
    DatasetCorruptError,
    DatasetMismatchError,
    SuboptimalDataset,
    as_env_batch,
    check_compatible,
    collect_suboptimal,
    fake_transitions,
    pseudo_label,
)

__all__ = [
    "MEMMAP_ABOVE",
    "PRIOR_KEY",
    "AgentReplayBuffer",
    "KeepPrefixWriter",
    "make_agent_buffer",
    "LEARNED_REWARD_KEY",
    "REQUIRED_KEYS",
    "TRAJ_KEY",
    "DatasetCorruptError",
    "DatasetMismatchError",
    "SuboptimalDataset",
    "as_env_batch",
    "check_compatible",
    "collect_suboptimal",
    "export_policy",
    "fake_transitions",
    "load_policy",
    "pseudo_label",
    "save_policy",
]
