"""Deep TAMER's teacher: the Q-value of a fully trained SAC agent rates each state-action pair
(the paper's appendix "Deep TAMER", adjustment 1)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import torch
import yaml
from tensordict import TensorDict, TensorDictBase
from torchrl.data import TensorSpec

from sdp_torchrl.agents import SACAgent, SACConfig
from sdp_torchrl.envs import make_env

_TRAIN_HINT = "train one with: python recipes/sac.py env_id={env_id} experiment=scalar"


def _find_checkpoint(path: str | Path) -> tuple[Path, Path]:
    """``(state.pt, config.yaml)`` of an oracle run, given its run folder, its
    ``checkpoint`` folder or the ``state.pt`` file itself (the layout of ``recipes/sac.py``)."""
    path = Path(path)
    if path.is_file():
        state = path
    elif (path / "checkpoint" / "state.pt").is_file():
        state = path / "checkpoint" / "state.pt"
    else:
        state = path / "state.pt"
    config = state.parent.parent / "config.yaml"
    if not state.is_file() or not config.is_file():
        raise FileNotFoundError(
            f"No SAC oracle checkpoint at {path} (expected <run_dir>/checkpoint/state.pt and "
            f"<run_dir>/config.yaml, as recipes/sac.py writes them); "
            + _TRAIN_HINT.format(env_id="<task>") + f" run_dir={path}")
    return state, config


def load_sac_agent(
    path: str | Path,
    *,
    env_id: str | None = None,
    obs_dim: int | None = None,
    action_spec: TensorSpec | None = None,
    device: str | torch.device | None = None,
) -> SACAgent:
    """Rebuilds the SAC agent an oracle run of ``recipes/sac.py`` checkpointed.

    The run folder's ``config.yaml`` holds the resolved SAC config (``resolved_sac``: the
    network sizes) and the task (``env_id``); ``checkpoint/state.pt`` holds the agent's
    ``state_dict`` under ``"agent"``.

    Args:
        path: the run folder, its ``checkpoint`` folder, or the ``state.pt`` file.
        env_id: if given, the task the caller needs; a checkpoint of another task fails.
        obs_dim: observation size; with ``action_spec`` it avoids building the task's env.
        action_spec: the env's action spec (the actor's tanh bounds).
        device: where the agent is rebuilt, whatever device the oracle trained on (None:
            torch's default device, the CPU unless set).

    Returns:
        The agent, on ``device``, with the checkpoint's actor, critics and temperature.

    Raises:
        FileNotFoundError: the path holds no oracle checkpoint (the message says how to
            train one).
        ValueError: the checkpoint is of another task than ``env_id``.

    Examples:
        >>> agent = load_sac_agent("runs/sac/dmc_cartpole-swingup/seed0")  # doctest: +SKIP
    """
    state_path, config_path = _find_checkpoint(path)
    config = yaml.safe_load(config_path.read_text())
    saved_env = config.get("env_id")
    if env_id is not None and saved_env is not None and saved_env != env_id:
        raise ValueError(f"{path} holds a SAC oracle of {saved_env}, not of {env_id}; "
                         + _TRAIN_HINT.format(env_id=env_id))
    sac_cfg = SACConfig().override(**config["resolved_sac"])
    if obs_dim is None or action_spec is None:
        env = make_env(saved_env or env_id)
        obs_dim = env.observation_spec["observation"].shape[-1]
        action_spec = env.action_spec
        env.close()
    agent = SACAgent(sac_cfg, obs_dim, action_spec, reward_key="reward", device=device)
    # map_location: an oracle trained on a GPU still teaches a CPU run (and a CPU oracle a
    # GPU run); load_state_dict copies onto the agent's device.
    state = torch.load(state_path, map_location="cpu", weights_only=False)
    agent.load_state_dict(state["agent"])
    return agent


class QValueTeacher:
    """A scalar teacher whose rating is a trained SAC agent's Q*(s, a) (the paper's Deep TAMER).

    For a segment ``[B, T]`` the rating is ``Σ_t Q*(s_t, a_t)``; Deep TAMER asks about
    single state-action pairs (``T = 1``), so it is just ``Q*(s, a)``. SAC holds two
    critics; ``reduce="mean"`` (default) averages them, the estimate of the return under the
    oracle's policy with neither critic's bias favoured; ``"min"`` takes the pessimistic
    value that SAC's own target uses. The paper does not say which. Every query is answered
    (``mask`` all True) and the rating is deterministic. The critics run on the agent's
    device; ratings come back on the segments' device.

    Args:
        agent_or_checkpoint_path: a trained :class:`~sdp_torchrl.agents.SACAgent`, or an
            oracle run folder / checkpoint (see :func:`load_sac_agent`).
        reduce: ``"mean"`` or ``"min"`` over the two critics.
        name: identifier for logs and the feedback store.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.agents import SACAgent, sac_preset
        >>> from sdp_torchrl import make_env
        >>> env = make_env("dmc:pendulum-swingup")
        >>> cfg = sac_preset("dmc:pendulum-swingup", "scalar", "cpu").override(hidden_sizes=(8,))
        >>> teacher = QValueTeacher(SACAgent(cfg, 3, env.action_spec))
        >>> seg = TensorDict(observation=torch.zeros(2, 1, 3), action=torch.zeros(2, 1, 1),
        ...                  batch_size=[2, 1])
        >>> out = teacher.answer(TensorDict(segment=seg, batch_size=[2]))
        >>> out["rating"].shape, out["rating"].dtype, bool(out["mask"].all())
        (torch.Size([2]), torch.float32, True)
    """

    kind: Literal["preference", "scalar"] = "scalar"

    def __init__(
        self,
        agent_or_checkpoint_path: SACAgent | str | Path,
        *,
        reduce: Literal["mean", "min"] = "mean",
        name: str = "q_value",
    ) -> None:
        if reduce not in ("mean", "min"):
            raise ValueError(f"reduce must be 'mean' or 'min', got {reduce!r}.")
        agent = agent_or_checkpoint_path
        if not isinstance(agent, SACAgent):
            agent = load_sac_agent(agent)
        self.agent = agent
        self.reduce = reduce
        self.name = name

    def observe_returns(self, mean_return: float, episode_length: int) -> None:
        """No-op: Q* needs no adaptive threshold.

        Args:
            mean_return: ignored.
            episode_length: ignored.
        """

    @torch.no_grad()
    def state_dict(self) -> dict[str, Any]:
        """``{}``: Q* is fixed, loaded from its checkpoint when the teacher is built."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Nothing to restore (see :meth:`state_dict`)."""

    def q_values(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Both critics' Q*(s, a), critics last: ``[*batch, 2]``.

        Args:
            observation: ``[*batch, obs_dim]``.
            action: ``[*batch, act_dim]``.
        """
        loss = self.agent.loss
        device = self.agent.device
        td = TensorDict(observation=observation.to(device=device, dtype=torch.float32),
                        action=action.to(device=device, dtype=torch.float32),
                        batch_size=observation.shape[:-1], device=device)
        values = []
        params = loss.qvalue_network_params
        for i in range(params.batch_size[0]):
            # SACLoss keeps the critics' weights stacked outside the module; each is swapped
            # in for its own pass.
            with params[i].to_module(loss.qvalue_network):
                values.append(loss.qvalue_network(td.clone(False)).get("state_action_value"))
        return torch.cat(values, dim=-1)

    def answer(self, queries: TensorDictBase) -> TensorDictBase:
        """Rate a scalar query batch by the oracle's Q-value.

        Args:
            queries: batch ``[B]`` with ``"segment"`` (``[B, T]``) holding ``"observation"``
                and ``"action"``.

        Returns:
            A tensordict of batch ``[B]`` with float32 ``"rating"`` and bool ``"mask"``, as
            :class:`~sdp_torchrl.feedback.ScriptedScalarTeacher` answers.
        """
        if queries.batch_dims != 1:
            raise ValueError(f"a query batch has batch [B], got {tuple(queries.batch_size)}.")
        segment = queries.get("segment")
        if segment.batch_dims != 2:
            raise ValueError(f"segment must have batch [B, T], got {tuple(segment.batch_size)}.")
        observation = segment.get("observation")
        q = self.q_values(observation, segment.get("action"))
        q = q.mean(-1) if self.reduce == "mean" else q.amin(-1)
        rating = q.sum(-1).float().to(queries.device or observation.device)
        return TensorDict(rating=rating, mask=torch.ones_like(rating, dtype=torch.bool),
                          batch_size=queries.batch_size, device=queries.device)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, reduce={self.reduce!r})"
