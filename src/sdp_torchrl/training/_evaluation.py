"""Deterministic evaluation with the true reward or the success rate."""

from __future__ import annotations

import numpy as np
import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sdp_torchrl.envs import render_frame
from sdp_torchrl.utils import module_device


@torch.no_grad()
def evaluate(
    env: EnvBase,
    policy: TensorDictModuleBase,
    num_episodes: int,
    *,
    record_video: bool = False,
    video_size: int = 128,
    video_frames: int | None = None,
) -> tuple[dict[str, float], np.ndarray | None]:
    """Runs ``num_episodes`` episodes with the deterministic (mean) action.

    Reports the paper's metric for the env's suite: the mean undiscounted *true* return for
    DMControl, and for Meta-World the success rate in % (an episode counts as a success if
    ``success`` is set at any step, as in PEBBLE's evaluation). The return is reported for
    both suites. Never the learned reward: the reference code logged the predicted return
    here by mistake.

    The env steps on its own device (the CPU for :func:`~sdp_torchrl.make_env`) and the
    policy on the device of its parameters: where the two differ, the rollout moves each
    step's data to the policy and the action back (``auto_cast_to_device``); where they
    agree it skips those casts.

    Args:
        env: an env from :func:`sdp_torchrl.make_env`.
        policy: the actor, on any device.
        num_episodes: episodes to average over (paper: 10).
        record_video: also return the frames of the first episode.
        video_size: frame side in pixels for the video.
        video_frames: record at most this many frames (None: the whole episode). Software
            EGL rendering costs tens of milliseconds a frame on a CPU.

    Returns:
        ``(metrics, frames)``: ``metrics`` holds ``eval/return`` (and for Meta-World
        ``eval/success_rate``) plus ``eval/score``, the paper's metric; ``frames`` is a
        ``(T, H, W, 3)`` uint8 array or None.
    """
    task = env.task
    cast = module_device(policy) not in (None, env.device)
    if cast and env.device is None:
        raise ValueError(f"The policy runs on {module_device(policy)} but the env declares no "
                         "device to send its actions to; build it with make_env (CPU).")
    returns, successes, frames = [], [], []
    for episode in range(num_episodes):
        record = record_video and episode == 0
        limit = video_frames if video_frames is not None else task.episode_length

        def callback(e, _td, record=record, limit=limit):
            if record and len(frames) < limit:
                frames.append(render_frame(e, video_size))

        with set_exploration_type(ExplorationType.DETERMINISTIC):
            traj = env.rollout(task.episode_length, policy, callback=callback,
                               break_when_any_done=True, auto_cast_to_device=cast)
        returns.append(float(traj["next", "reward"].sum()))
        if ("next", "success") in traj.keys(True):
            successes.append(bool(traj["next", "success"].any()))
    metrics = {"eval/return": float(np.mean(returns))}
    if task.metric == "success_rate":
        metrics["eval/success_rate"] = 100.0 * float(np.mean(successes))
        metrics["eval/score"] = metrics["eval/success_rate"]
    else:
        metrics["eval/score"] = metrics["eval/return"]
    return metrics, (np.stack(frames) if frames else None)
