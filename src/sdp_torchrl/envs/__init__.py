"""Env ids -> TorchRL envs, with each task's evaluation metric and ``r_min``."""

from sdp_torchrl.envs._make import ENV_DEVICE, make_env, observation_keys, render_frame
from sdp_torchrl.envs._tasks import SUITES, TASKS, SuiteSpec, TaskSpec, UnknownEnvError, get_task

__all__ = [
    "ENV_DEVICE",
    "SUITES",
    "TASKS",
    "SuiteSpec",
    "TaskSpec",
    "UnknownEnvError",
    "get_task",
    "make_env",
    "observation_keys",
    "render_frame",
]
