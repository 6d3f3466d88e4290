"""Deep TAMER (Warnell et al., 2018) as the paper adapts it: the scalar-feedback baseline.

The paper's adjustments (appendix "Deep TAMER"):

1. The teacher's real-valued scalar for a state-action pair is the Q-value of a fully
   trained SAC agent (:class:`QValueTeacher`), "representative of the return" as TAMER's
   human feedback is meant to be.
2. Feedback is per state-action pair, so Deep TAMER gets ``segment size x budget`` labels
   where the other baselines rate whole segments (:func:`deep_tamer_feedback`).
3. The reward model is fit by regression: the loop's ``RatingMSELoss`` on length-1
   segments is exactly that.
4. The actions are continuous, so a separate actor acts greedily on the learned reward
   (:class:`GreedyRewardAgent`): it maximises r̂(s, a) with no critic (γ = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch
import yaml
from tensordict import TensorDict, TensorDictBase
from torchrl.data import TensorSpec
from torchrl.modules.distributions.utils import rsample_and_log_prob

from sdp_torchrl.agents import SACAgent, SACConfig, adam, make_actor
from sdp_torchrl.envs import make_env
from sdp_torchrl.loop import FeedbackConfig, HumanInTheLoopTrainer
from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.rewards._transforms import LEARNED_REWARD
from sdp_torchrl.utils import override_fields, resolve_device

__all__ = [
    "DeepTAMERConfig",
    "DeepTAMERTrainer",
    "GreedyRewardAgent",
    "QValueTeacher",
    "deep_tamer_feedback",
    "load_sac_agent",
]

_TRAIN_HINT = "train one with: python recipes/sac.py env_id={env_id} experiment=scalar"


# ------------------------------------------------------------------------- teacher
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


# ------------------------------------------------------------------- feedback schedule
def deep_tamer_feedback(fb_cfg: FeedbackConfig, segment_size: int = 50) -> FeedbackConfig:
    """The feedback schedule of Deep TAMER from the other baselines' scalar schedule.

    Feedback is per state-action pair (segment length 1); to give Deep TAMER as much
    feedback as the baselines that rate ``segment_size``-step segments, its budget and its
    queries per session are ``segment_size`` times theirs (the paper's appendix). Deep
    TAMER has no unsupervised exploration (that is PEBBLE's component; the paper gives
    every baseline the sub-optimal data, i.e. the random steps, not PEBBLE's exploration),
    and the greedy actor cannot follow a state-only intrinsic reward anyway, so
    ``schedule.unsup_steps = 0``.

    Args:
        fb_cfg: the scalar schedule of the other baselines.
        segment_size: the segment length those baselines rate (the paper: 50).

    Returns:
        ``fb_cfg`` with ``queries.kind="scalar"``, ``queries.segment_length=1``,
        ``queries.budget`` and ``queries.per_session`` times ``segment_size``, and
        ``schedule.unsup_steps=0``.

    Examples:
        >>> from sdp_torchrl.loop import feedback_preset
        >>> fb = deep_tamer_feedback(feedback_preset("dmc:walker-walk", "scalar"))
        >>> fb.queries.segment_length, fb.queries.budget, fb.queries.per_session
        (1, 5000, 1000)
        >>> fb.schedule.unsup_steps
        0
    """
    if segment_size < 1:
        raise ValueError(f"segment_size must be >= 1, got {segment_size}.")
    queries = fb_cfg.queries
    return fb_cfg.override(
        queries={"kind": "scalar", "segment_length": 1, "budget": queries.budget * segment_size,
                 "per_session": queries.per_session * segment_size},
        schedule={"unsup_steps": 0})


# --------------------------------------------------------------------- greedy actor
class GreedyRewardAgent:
    """An actor that maximises the learned reward r̂(s, π(s)) directly: Deep TAMER's policy.

    Deep TAMER acts greedily on the learned (human) reward, i.e. SAC with γ = 0, where the
    soft Q-function is r̂ itself, so no critic is learned. Each :meth:`update` is one actor
    step on ``α·log π(a|s) − r̂(s, a)`` with ``a`` a reparameterised tanh-Gaussian sample,
    and one step of SAC's temperature loss towards the target entropy ``−act_dim``. The
    entropy term is kept because the collector samples from this actor: without it the
    std collapses to its lower bound and the query pool sees one action per state. The
    reward model is frozen in the step (gradients reach only the actor and α; the reward
    model's ``.grad`` stays untouched).

    It offers what :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer` uses of an agent:
    ``actor``, ``update``, ``reset_critic`` (a no-op), ``set_reward_key``, ``reward_key``,
    ``cfg``, ``device`` and ``state_dict``/``load_state_dict``.

    Args:
        cfg: SAC hyperparameters; read are ``hidden_sizes``, ``log_std_bounds``,
            ``actor_lr``/``actor_betas``, ``alpha_lr``/``alpha_betas``, ``init_temperature``
            (and, by the trainer, ``batch_size`` and ``updates_per_step``).
        obs_dim: size of the flat ``"observation"``.
        action_spec: the env's action spec (bounds of the tanh squashing).
        reward_model: the learned reward, read through ``member_rewards(obs, act).mean(-1)``.
        entropy: keep the learnable-temperature entropy term (False: α = 0, pure greedy).
        device: where the actor and α live (None: torch's default device, the CPU unless set); the reward model must be there
            too.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.agents import sac_preset
        >>> from sdp_torchrl import make_env
        >>> env = make_env("dmc:pendulum-swingup")
        >>> cfg = sac_preset("dmc:pendulum-swingup", "scalar", "cpu").override(hidden_sizes=(8,))
        >>> agent = GreedyRewardAgent(cfg, 3, env.action_spec, RewardEnsemble(3, 1))
        >>> out = agent.update(TensorDict(observation=torch.zeros(4, 3), batch_size=[4]))
        >>> sorted(out.keys())
        ['alpha', 'entropy', 'learned_reward', 'loss_actor', 'loss_alpha']
    """

    def __init__(
        self,
        cfg: SACConfig,
        obs_dim: int,
        action_spec: TensorSpec,
        reward_model: RewardEnsemble,
        *,
        entropy: bool = True,
        device: str | torch.device | None = None,
    ) -> None:
        self.cfg = cfg
        self.device = resolve_device(device)
        self.obs_dim = obs_dim
        self.action_spec = action_spec
        self.reward_model = reward_model
        self.entropy = entropy
        self.reward_key = LEARNED_REWARD
        self.actor = make_actor(cfg, obs_dim, action_spec, self.device)
        with torch.no_grad():
            self.actor(TensorDict(observation=torch.zeros(1, obs_dim, device=self.device),
                                  batch_size=[1]))
        self.target_entropy = -float(action_spec.shape[-1])
        # On the actor's device: one device per fused Adam.
        self.log_alpha = torch.nn.Parameter(torch.tensor(math.log(cfg.init_temperature),
                                                         device=self.device))
        self.actor_optim = adam(self.actor.parameters(), cfg.actor_lr, cfg.actor_betas)
        self.alpha_optim = adam([self.log_alpha], cfg.alpha_lr, cfg.alpha_betas)
        self.num_updates = 0

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One actor (and temperature) step on the ``"observation"`` of ``batch``.

        Args:
            batch: transitions; only ``"observation"`` is read (the reward comes from the
                reward model at the actor's own action, not from the stored one).

        Returns:
            Detached metrics: ``loss_actor``, ``loss_alpha``, ``alpha``, ``entropy``
            (``−log π`` of the sampled action) and ``learned_reward`` (mean r̂ of it).

        Raises:
            ValueError: if :meth:`set_reward_key` named a reward other than the learned one
                (e.g. the unsupervised phase's ``"intrinsic_reward"``).
        """
        if self.reward_key != LEARNED_REWARD:
            raise ValueError(
                f"GreedyRewardAgent maximises the learned reward model, not {self.reward_key!r}: "
                "with no critic it can only follow a reward that is a differentiable function "
                "of the action. Run Deep TAMER with fb.schedule.unsup_steps=0.")
        obs = batch.get("observation")
        td = TensorDict(observation=obs, batch_size=obs.shape[:-1])
        dist = self.actor.get_dist(td)
        action, log_prob = rsample_and_log_prob(dist)
        if log_prob.shape != obs.shape[:-1]:
            log_prob = log_prob.reshape(obs.shape[:-1])
        reward = self.reward_model.member_rewards(obs, action).mean(-1)
        alpha = (self.log_alpha.exp().detach() if self.entropy
                 else torch.zeros((), device=self.device))
        loss_actor = (alpha * log_prob - reward).mean()
        actor_params = [p for p in self.actor.parameters() if p.requires_grad]
        self.actor_optim.zero_grad(set_to_none=True)
        # inputs=: the gradient flows through r̂ to the action but is only accumulated on the
        # actor, so the reward model stays frozen (and its .grad clean) in this step.
        loss_actor.backward(inputs=actor_params)
        self.actor_optim.step()
        loss_alpha = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        if self.entropy:
            self.alpha_optim.zero_grad(set_to_none=True)
            loss_alpha.backward(inputs=[self.log_alpha])
            self.alpha_optim.step()
        self.num_updates += 1
        return TensorDict(loss_actor=loss_actor, loss_alpha=loss_alpha, alpha=alpha,
                          entropy=-log_prob.mean(), learned_reward=reward.mean()).detach()

    def set_reward_key(self, key: str) -> None:
        """Records which reward the loop wants followed.

        There is no critic to point at a reward entry: the actor always differentiates the
        reward model. Any key other than ``"learned_reward"`` makes :meth:`update` raise.

        Args:
            key: a reward entry name under ``"next"``.
        """
        self.reward_key = key

    def reset_critic(self) -> None:
        """No-op: with γ = 0 there is no critic to reset (PEBBLE's reset does not apply)."""

    def state_dict(self) -> dict:
        """Everything needed to resume: actor, temperature, optimisers, update count."""
        return {
            "actor": self.actor.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_optim": self.actor_optim.state_dict(),
            "alpha_optim": self.alpha_optim.state_dict(),
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restores what :meth:`state_dict` returned.

        Args:
            state: a :meth:`state_dict`.
        """
        self.actor.load_state_dict(state["actor"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])  # copy_: onto this agent's device
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.alpha_optim.load_state_dict(state["alpha_optim"])
        self.num_updates = state["num_updates"]


def greedy_agent(sac_cfg: SACConfig, obs_dim: int, action_spec: TensorSpec,
                 reward_model: RewardEnsemble, device: torch.device) -> GreedyRewardAgent:
    """The agent factory of a Deep TAMER run (``build_parts(make_agent=...)``): the greedy
    actor on ``reward_model``."""
    return GreedyRewardAgent(sac_cfg, obs_dim, action_spec, reward_model, device=device)


# -------------------------------------------------------------------------- trainer
@dataclass(frozen=True)
class DeepTAMERConfig:
    """Deep TAMER's own options.

    Attributes:
        teacher_checkpoint: the SAC oracle whose Q-value teaches (a ``recipes/sac.py`` run
            folder); used when no ``teacher`` is passed to the trainer.
        segment_size: the other baselines' segment length, by which budget and queries per
            session are multiplied (:func:`deep_tamer_feedback`; the paper: 50).
    """

    teacher_checkpoint: str | None = None
    segment_size: int = 50

    def override(self, **changes: Any) -> DeepTAMERConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "Deep TAMER config", changes)


class DeepTAMERTrainer(HumanInTheLoopTrainer):
    """Deep TAMER on the shared loop: Q*-valued per-pair feedback and a greedy actor.

    Its agent is a :class:`GreedyRewardAgent` on the trainer's reward model, handed in as
    a part by :meth:`build`. The reward model is fit by the loop's rating regression; the
    feedback schedule is the caller's (the method registry applies
    :func:`deep_tamer_feedback`: segment length 1, ``segment_size`` x budget). PEBBLE's
    critic reset is a no-op and its reset updates are extra actor steps.

    Args:
        *args, **kwargs: as :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`; a ``teacher``
            given to :meth:`build` (e.g. a :class:`QValueTeacher`) is used as is.
        method_cfg: Deep TAMER's options; without a ``teacher``, :meth:`build` loads its
            ``teacher_checkpoint`` into a :class:`QValueTeacher` on the trainer env's specs and the
            trainer's device (from whatever device the oracle trained on).

    Raises:
        ValueError: if neither a teacher nor a ``teacher_checkpoint`` is given, if the
            schedule has unsupervised exploration steps, or is not scalar feedback.
        FileNotFoundError: if ``teacher_checkpoint`` holds no oracle checkpoint.
    """

    def __init__(self, *args: Any, method_cfg: DeepTAMERConfig | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method_cfg = method_cfg or DeepTAMERConfig()
        check_deep_tamer_feedback(self.cfg)

    @classmethod
    def build(cls, env_id: str, sac_cfg: SACConfig, fb_cfg: FeedbackConfig, *args: Any,
              method_cfg: DeepTAMERConfig | None = None, teacher: Any = None,
              device: str | torch.device | None = None, parts: dict[str, Any] | None = None,
              **kwargs: Any) -> DeepTAMERTrainer:
        """PEBBLE's parts with a :class:`GreedyRewardAgent` as the agent (and, without a
        ``teacher``, the :class:`QValueTeacher` of ``method_cfg.teacher_checkpoint``);
        arguments as :meth:`~sdp_torchrl.loop.HumanInTheLoopTrainer.build`."""
        method_cfg = method_cfg or DeepTAMERConfig()
        check_deep_tamer_feedback(fb_cfg)
        checkpoint = method_cfg.teacher_checkpoint
        if teacher is None:
            if checkpoint is None:
                raise ValueError(
                    "Deep TAMER's teacher is the Q-value of a trained SAC agent: pass "
                    "teacher=QValueTeacher(...) or DeepTAMERConfig(teacher_checkpoint=<run dir>); "
                    + _TRAIN_HINT.format(env_id="<task>"))
            _find_checkpoint(checkpoint)  # fail before any env is built
            # Built before build_parts seeds torch: a run's random stream after construction
            # is PEBBLE's.
            teacher = QValueTeacher(load_sac_agent(checkpoint, env_id=env_id,
                                                   device=resolve_device(device)))
        return super().build(env_id, sac_cfg, fb_cfg, *args, teacher=teacher, device=device,
                             parts={"make_agent": greedy_agent,
                                    **(parts or {})},
                             method_cfg=method_cfg, **kwargs)


def check_deep_tamer_feedback(fb_cfg: FeedbackConfig) -> None:
    """Deep TAMER takes scalar feedback and has no unsupervised exploration.

    Raises:
        ValueError: for preference feedback or ``schedule.unsup_steps > 0``.
    """
    if fb_cfg.queries.kind != "scalar":
        raise ValueError(f"Deep TAMER takes scalar feedback, not {fb_cfg.queries.kind!r}.")
    if fb_cfg.schedule.unsup_steps > 0:
        raise ValueError(
            f"Deep TAMER has no unsupervised exploration (got schedule.unsup_steps="
            f"{fb_cfg.schedule.unsup_steps}): its greedy actor cannot follow the "
            "state-entropy reward. Set fb.schedule.unsup_steps=0 (deep_tamer_feedback "
            "does).")
