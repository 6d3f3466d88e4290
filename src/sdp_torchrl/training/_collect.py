"""A TorchRL collector that steps a CPU env with a policy on the training device."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import EnvBase

from sdp_torchrl.envs import ENV_DEVICE
from sdp_torchrl.utils import resolve_device


def make_collector(
    env: EnvBase,
    policy,
    *,
    frames_per_batch: int,
    total_frames: int,
    device: str | torch.device | None = None,
    storing_device: str | torch.device | None = None,
    **kwargs: Any,
) -> Collector:
    """A :class:`~torchrl.collectors.Collector` with the env on the CPU and the policy and
    the collected batches on ``device``.

    The placement is the collector's own: ``env_device`` is the CPU (both suites are CPU
    simulators), ``policy_device`` and ``storing_device`` are ``device``, so each step's
    observation goes to the policy's device, its action back to the env, and every batch
    arrives on ``device``, ready for a replay buffer there. A parameter-free policy
    (:class:`~torchrl.envs.utils.RandomPolicy`) draws its actions on the env's device.

    A policy with parameters must already be on ``device``: given another one, TorchRL
    would run a *copy* of it there, which the agent's updates would never reach. That is
    refused here rather than left to go stale silently.

    Args:
        env: the env (from :func:`~sdp_torchrl.make_env`).
        policy: the actor, or a parameter-free policy.
        frames_per_batch: env steps per yielded batch.
        total_frames: env steps in all (-1: endless).
        device: where the policy runs and batches are stored
            (:func:`~sdp_torchrl.utils.resolve_device`; None: torch's default device, the CPU unless set).
        storing_device: where batches are stored instead, e.g. the CPU for data bound for
            disk; None: ``device``.
        **kwargs: further :class:`~torchrl.collectors.Collector` arguments (``postproc``,
            ``init_random_frames``, ``exploration_type``...).

    Returns:
        The collector.

    Raises:
        ValueError: if the policy's parameters are not all on ``device``.

    Examples:
        >>> from torchrl.envs.utils import RandomPolicy
        >>> from sdp_torchrl import make_env
        >>> env = make_env("dmc:pendulum-swingup")
        >>> collector = make_collector(env, RandomPolicy(env.action_spec), frames_per_batch=4,
        ...                            total_frames=4, device="cpu")
        >>> next(iter(collector)).device
        device(type='cpu')
    """
    device = resolve_device(device)
    storing_device = device if storing_device is None else resolve_device(storing_device)
    # Parameters and buffers, as TorchRL compares both: any mismatch makes it run a deep
    # copy of the policy that the agent's updates never reach.
    tensors = ([*policy.parameters(), *policy.buffers()] if isinstance(policy, nn.Module)
               else [])
    if tensors:
        wrong = sorted({str(t.device) for t in tensors if t.device != device})
        if wrong:
            raise ValueError(
                f"The policy's parameters or buffers are on {wrong}, but the collector runs "
                f"it on {device}; build the agent on that device (SACAgent(..., device=...)).")
        policy_device = device
    else:
        # Nothing to place: draw the actions where the env wants them (and tell TorchRL it
        # need not look for parameters).
        policy_device = ENV_DEVICE
        kwargs.setdefault("trust_policy", True)
    return Collector(env, policy, frames_per_batch=frames_per_batch, total_frames=total_frames,
                     env_device=ENV_DEVICE, policy_device=policy_device, storing_device=storing_device,
                     **kwargs)
