"""sdp_torchrl: human-in-the-loop RL with Sub-optimal Data Pre-training, built on TorchRL."""

import os

# Must be set before mujoco is imported anywhere: headless EGL rendering on CPU machines.
os.environ.setdefault("MUJOCO_GL", "egl")

from sdp_torchrl.envs import TASKS, TaskSpec, UnknownEnvError, get_task, make_env, render_frame  # noqa: E402

__version__ = "0.1.0"

__all__ = ["TASKS", "TaskSpec", "UnknownEnvError", "get_task", "make_env", "render_frame"]
