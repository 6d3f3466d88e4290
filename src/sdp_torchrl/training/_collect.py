"""A TorchRL collector that steps a CPU env with a policy on the training device."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from tqdm.auto import tqdm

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


def collect_and_update(
    collector: Collector,
    *,
    store: Callable[[TensorDictBase], None],
    update: Callable[[], Any] | None = None,
    updates_per_step: int = 1,
    after_batch: Callable[[TensorDictBase], None] | None = None,
    bar=None,
) -> Any:
    """Every phase's loop: for each collected batch, store it, then take
    ``updates_per_step`` updates per env step of it, then call ``after_batch``.

    One loop for the random steps (``update=None``), PEBBLE's exploration, SDP's agent update
    phase and the feedback phase, so a change of the schedule (blocks, updates per step)
    reaches them all. The collector is shut down at the end, its env left open (the next
    phase steps it on).

    Args:
        collector: from :func:`make_collector`; its ``frames_per_batch`` is the block.
        store: writes a batch where it belongs (agent buffer, query pool...).
        update: one gradient step; its return value is kept (None: no updates).
        updates_per_step: gradient steps per env step of a batch.
        after_batch: called after a batch's updates (step counting, evaluation, sessions).
        bar: a progress bar to move by each batch's size (None: none).

    Returns:
        The last update's return value (None if there was none).
    """
    out = None
    for batch in collector:
        store(batch)
        if update is not None:
            for _ in range(batch.numel() * updates_per_step):
                out = update()
        if bar is not None:
            bar.update(batch.numel())
        if after_batch is not None:
            after_batch(batch)
    if bar is not None:
        bar.close()
    collector.shutdown(close_env=False)
    return out


def progress_bar(**kwargs: Any) -> tqdm:
    """A tqdm bar (``kwargs`` as tqdm's) that redraws twice a second on a terminal and
    every 30 s into a log file, so that a batch job's log is not one line per update."""
    return tqdm(dynamic_ncols=True, mininterval=0.5 if sys.stderr.isatty() else 30.0, **kwargs)
