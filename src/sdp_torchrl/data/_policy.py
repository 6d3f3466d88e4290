"""Policy checkpoints: an actor saved with what rebuilds it, for sub-optimal data collection.

A partially trained policy of one task collects the prior data of another task of the same
robot (the paper's transfer experiment), and a fully trained one the high-quality ablation
source; :func:`~sdp_torchrl.data.collect_suboptimal` takes either as a checkpoint path.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.collectors import RandomPolicy
from torchrl.envs import EnvBase

from sdp_torchrl.agents import SACAgent, SACConfig, make_actor
from sdp_torchrl.envs import get_task, make_env
from sdp_torchrl.training import load_checkpoint
from sdp_torchrl.utils import package_version

_POLICY_FORMAT = "sdp_torchrl.policy"


def _env_task(env: EnvBase) -> Any:
    return getattr(env, "task", None)


def _linear_layers(actor: nn.Module) -> list[nn.Linear]:
    return [m for m in actor.modules() if isinstance(m, nn.Linear)]


def save_policy(
    path: str | os.PathLike,
    actor: nn.Module,
    env_id: str,
    sac_cfg: SACConfig,
    *,
    obs_dim: int | None = None,
) -> Path:
    """Saves an actor from :func:`~sdp_torchrl.agents.make_actor` as a policy checkpoint.

    The file holds the actor's state dict, the :class:`~sdp_torchrl.agents.SACConfig`
    fields it was built from, its observation and action sizes and the env id it was
    trained on: enough for :func:`load_policy` to rebuild it, and for
    :func:`collect_suboptimal` to record it as a dataset's source. The weights are saved
    as CPU copies, so an actor trained on a GPU loads anywhere. Written to a temporary
    file and renamed, so a crash never leaves a truncated checkpoint.

    Args:
        path: the checkpoint file.
        actor: the actor, as built by ``make_actor(sac_cfg, obs_dim, action_spec)``.
        env_id: the env the actor was trained on.
        sac_cfg: the config the actor was built from.
        obs_dim: the observation size; read off the actor's first linear layer if omitted.

    Returns:
        ``path``.

    Examples:
        >>> from sdp_torchrl.agents import SACAgent, SACConfig, make_actor
        >>> env = make_env("dmc:cartpole-swingup")
        >>> cfg = SACConfig(hidden_sizes=(32, 32))
        >>> actor = make_actor(cfg, 5, env.action_spec)
        >>> save_policy("/tmp/cartpole_policy.pt", actor, env.task.env_id, cfg)
        PosixPath('/tmp/cartpole_policy.pt')
    """
    path = Path(path)
    linears = _linear_layers(actor)
    if not linears:
        raise ValueError("save_policy expects an actor from make_actor (no linear layer found).")
    obs_dim = int(obs_dim if obs_dim is not None else linears[0].in_features)
    state = {
        "format": _POLICY_FORMAT,
        "format_version": 1,
        "env_id": env_id,
        "robot": get_task(env_id).robot,
        "obs_dim": obs_dim,
        # The actor's head emits (loc, log_std) per action dimension.
        "action_dim": linears[-1].out_features // 2,
        "sac_config": dataclasses.asdict(sac_cfg),
        "state_dict": {k: v.detach().cpu() for k, v in actor.state_dict().items()},
        "library_version": package_version(),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)
    return path


def export_policy(path: str | os.PathLike, sac_run: str | os.PathLike, env_id: str,
                  sac_cfg: SACConfig) -> Path:
    """Saves the actor of a ``recipes/sac.py`` run as a policy checkpoint (:func:`save_policy`).

    The actor is rebuilt from ``sac_cfg`` and loaded from the run's last checkpoint
    (``sac_run/checkpoint/state.pt``): what ``prior_policy=`` and the transfer recipe's
    prior-task data read.

    Args:
        path: the policy checkpoint to write.
        sac_run: the SAC run's folder.
        env_id: the env the run trained on.
        sac_cfg: the SAC config the run trained with (its ``config.yaml``'s ``resolved_sac``).

    Returns:
        ``path``.

    Examples:
        >>> from sdp_torchrl.training import save_checkpoint
        >>> env = make_env("dmc:cartpole-swingup")
        >>> cfg = SACConfig(hidden_sizes=(32, 32))
        >>> agent = SACAgent(cfg, 5, env.action_spec, reward_key="reward")
        >>> _ = save_checkpoint("/tmp/sac_run/checkpoint/state.pt", {"agent": agent.state_dict()})
        >>> export_policy("/tmp/sac_run/policy.pt", "/tmp/sac_run", env.task.env_id, cfg)
        PosixPath('/tmp/sac_run/policy.pt')
    """
    env = make_env(env_id)
    obs_dim = env.observation_spec["observation"].shape[-1]
    agent = SACAgent(sac_cfg, obs_dim, env.action_spec, reward_key="reward")
    agent.load_state_dict(load_checkpoint(Path(sac_run) / "checkpoint" / "state.pt")["agent"])
    env.close()
    return save_policy(path, agent.actor, env_id, sac_cfg, obs_dim=obs_dim)


def _read_policy(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise FileNotFoundError(f"No policy checkpoint at {path}.")
    try:
        # map_location: checkpoints written before save_policy kept CPU copies may hold
        # GPU tensors.
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt file
        raise ValueError(
            f"Policy checkpoint {path} could not be read ({type(err).__name__}: {err}); it may "
            "be truncated or not written by save_policy."
        ) from err
    if not isinstance(state, dict) or state.get("format") != _POLICY_FORMAT:
        raise ValueError(f"{path} is not a policy checkpoint written by save_policy.")
    return state


def load_policy(path: str | os.PathLike, env: EnvBase,
                device: str | torch.device | None = None) -> nn.Module:
    """Rebuilds an actor saved by :func:`save_policy`, for use in ``env``.

    A checkpoint trained on another task of the same robot is accepted (the transfer
    experiment: e.g. a ``walker-stand`` policy collecting data in ``walker-walk``).

    Args:
        path: the checkpoint file.
        env: the env the actor will act in; its action spec bounds the actor.
        device: where the actor is built (None: torch's default device, the CPU unless set).

    Returns:
        The actor (a TorchRL ``ProbabilisticActor`` reading ``"observation"``).

    Raises:
        ValueError: if the checkpoint is unreadable, or its robot or sizes differ from the env's.
    """
    path = Path(path)
    state = _read_policy(path)
    task = _env_task(env)
    if task is not None and state["robot"] != task.robot:
        raise ValueError(
            f"policy checkpoint {path} was trained on {state['env_id']} (robot {state['robot']}) "
            f"but the env is {task.env_id} (robot {task.robot}); a policy only transfers to "
            "tasks of the same robot."
        )
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    if (state["obs_dim"], state["action_dim"]) != (obs_dim, act_dim):
        raise ValueError(
            f"policy checkpoint {path} expects observation dim {state['obs_dim']} and action dim "
            f"{state['action_dim']} (trained on {state['env_id']}) but the env has {obs_dim} and "
            f"{act_dim}."
        )
    cfg = SACConfig().override(**state["sac_config"])
    actor = make_actor(cfg, obs_dim, env.action_spec, device)
    actor.load_state_dict(state["state_dict"])
    return actor


PolicyLike = Callable[[TensorDictBase], TensorDictBase] | str | os.PathLike


def _resolve_policy(
    policy: PolicyLike | None, env: EnvBase, source: str | None, device: torch.device
) -> tuple[Callable[[TensorDictBase], TensorDictBase], str, str | None]:
    """The policy to run, its source description and its checkpoint path (if any)."""
    if policy is None:
        return RandomPolicy(env.action_spec), source or "random", None
    if isinstance(policy, str | os.PathLike):
        ckpt = str(policy)
        # A named source on a checkpoint ("high-quality") keeps the path: the label says why,
        # the path says which policy.
        return load_policy(policy, env, device), (f"{source}: {ckpt}" if source else ckpt), ckpt
    if not callable(policy):
        raise TypeError(f"policy must be None, a checkpoint path or a callable, got {type(policy)}")
    return policy, source or f"callable: {type(policy).__name__}", None
