"""sdp_torchrl: human-in-the-loop RL with Sub-optimal Data Pre-training, built on TorchRL."""

import os

# Must be set before mujoco is imported anywhere: headless EGL rendering on CPU machines.
os.environ.setdefault("MUJOCO_GL", "egl")

from sdp_torchrl.agents import SACAgent, SACConfig, sac_preset  # noqa: E402
from sdp_torchrl.data import (  # noqa: E402
    AgentReplayBuffer,
    DatasetCorruptError,
    DatasetMismatchError,
    SuboptimalDataset,
    collect_suboptimal,
    fake_transitions,
    load_policy,
    make_agent_buffer,
    pseudo_label,
    save_policy,
)
from sdp_torchrl.envs import TASKS, TaskSpec, UnknownEnvError, get_task, make_env, render_frame  # noqa: E402
from sdp_torchrl.rewards import (  # noqa: E402
    BradleyTerryLoss,
    LearnedReward,
    PretrainMSELoss,
    RatingMSELoss,
    RewardEnsemble,
    relabel_buffer_,
)
from sdp_torchrl.sdp import (  # noqa: E402
    agent_update_phase,
    pretrain_reward_model,
    start_agent_update,
    start_feedback_phase,
)
from sdp_torchrl.utils import package_version  # noqa: E402

# pyproject.toml is the one place the version is written; the installed metadata carries it.
__version__ = package_version()

__all__ = [
    "TASKS",
    "AgentReplayBuffer",
    "BradleyTerryLoss",
    "DatasetCorruptError",
    "DatasetMismatchError",
    "LearnedReward",
    "PretrainMSELoss",
    "RatingMSELoss",
    "RewardEnsemble",
    "SACAgent",
    "SACConfig",
    "SuboptimalDataset",
    "TaskSpec",
    "UnknownEnvError",
    "agent_update_phase",
    "collect_suboptimal",
    "fake_transitions",
    "get_task",
    "load_policy",
    "make_agent_buffer",
    "make_env",
    "pretrain_reward_model",
    "pseudo_label",
    "relabel_buffer_",
    "render_frame",
    "sac_preset",
    "save_policy",
    "start_agent_update",
    "start_feedback_phase",
]
