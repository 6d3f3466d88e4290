"""The parts a human-in-the-loop trainer runs with, built from the configs in one place.

:func:`build_parts` is everything that used to happen in the trainer's constructor: it seeds
torch, builds the envs, the reward model, the agent, the agent buffer (clearing its scratch
folder), the query pool, the feedback store (making its folder) and the teacher. The
trainer only stores what it is given, so a user may build the parts, change one, and pass
them on.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torchrl.envs import TransformedEnv

from sdp_torchrl.agents import SACAgent, SACConfig, adam
from sdp_torchrl.data import (
    AgentReplayBuffer,
    SuboptimalDataset,
    check_compatible,
    make_agent_buffer,
)
from sdp_torchrl.envs import make_env
from sdp_torchrl.feedback import FeedbackStore, QueryPool, Teacher
from sdp_torchrl.loop._config import FeedbackConfig
from sdp_torchrl.loop._kinds import FeedbackKind, feedback_kind
from sdp_torchrl.rewards import LearnedReward, RewardEnsemble
from sdp_torchrl.utils import resolve_device

#: ``(sac_cfg, obs_dim, action_spec, reward_model, device) -> agent``: the policy learner.
AgentFactory = Callable[..., Any]
#: ``(reward_model) -> loss``: the reward-model loss.
RewardLossFactory = Callable[[RewardEnsemble], Any]


@dataclass
class TrainerParts:
    """What :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer` runs with.

    Attributes:
        env: the training env, with the ``labeller`` appended.
        eval_env: the evaluation env (its own seed).
        labeller: the :class:`~sdp_torchrl.rewards.LearnedReward` transform of ``env``, on
            ``reward_model``.
        reward_model: r̂(s, a).
        agent: the policy learner (a :class:`~sdp_torchrl.agents.SACAgent` unless a method
            builds its own); its critic reads the learned reward.
        buffer: the agent replay buffer, holding the run's ``fb_cfg.run_length()`` rows.
        pool: the query pool.
        store: the feedback store.
        teacher: who answers the queries.
        reward_loss: the reward-model loss.
        reward_optim: the reward model's optimiser, kept across sessions.
        kind: the feedback kind (``fb_cfg.queries.kind``).
        seed: the seed the parts were built with (the trainer's generators start from it).
        device: where the agent, the reward model and the buffer live.
        prior_data: an external sub-optimal dataset in place of the random steps, or None.
    """

    env: TransformedEnv
    eval_env: TransformedEnv
    labeller: LearnedReward
    reward_model: RewardEnsemble
    agent: Any
    buffer: AgentReplayBuffer
    pool: QueryPool
    store: FeedbackStore
    teacher: Teacher
    reward_loss: Any
    reward_optim: torch.optim.Optimizer
    kind: FeedbackKind
    seed: int
    device: torch.device
    prior_data: SuboptimalDataset | None = None

    def replace(self, **changes: Any) -> TrainerParts:
        """A copy with ``changes`` (e.g. ``teacher=...``); the other parts are shared."""
        return dataclasses.replace(self, **changes)


def check_teacher(teacher: Teacher, kind: FeedbackKind) -> None:
    """Refuses a teacher of the other kind, or one that checkpoints cannot save.

    Raises:
        ValueError: the teacher answers another kind of query.
        TypeError: it lacks ``state_dict`` / ``load_state_dict`` (the Teacher protocol).
    """
    if teacher.kind != kind.name:
        raise ValueError(f"A {teacher.kind} teacher cannot answer {kind.name} queries.")
    missing = [m for m in ("state_dict", "load_state_dict")
               if not callable(getattr(teacher, m, None))]
    if missing:
        raise TypeError(f"{type(teacher).__name__} lacks {missing}, which checkpoints call "
                        "(the Teacher protocol); return {} from state_dict if it keeps no "
                        "state between sessions.")


def sac_agent(sac_cfg: SACConfig, obs_dim: int, action_spec, reward_model: RewardEnsemble,
              device: torch.device) -> SACAgent:
    """The default policy learner: SAC whose critic reads the learned reward."""
    return SACAgent(sac_cfg, obs_dim, action_spec, reward_key="learned_reward", device=device)


def build_parts(
    env_id: str,
    sac_cfg: SACConfig,
    fb_cfg: FeedbackConfig,
    run_dir: str | Path,
    *,
    seed: int = 0,
    teacher: Teacher | None = None,
    prior_data: SuboptimalDataset | None = None,
    device: str | torch.device | None = None,
    reward_model: RewardEnsemble | None = None,
    agent: Any = None,
    buffer: AgentReplayBuffer | None = None,
    pool: QueryPool | None = None,
    store: FeedbackStore | None = None,
    make_agent: AgentFactory = sac_agent,
    make_reward_loss: RewardLossFactory | None = None,
) -> TrainerParts:
    """Builds every part of a run from its configs (the ones given are used as they are).

    Seeds torch first, so that the same seed builds the same networks. The buffer's
    memory-mapped files go to ``run_dir/buffer_storage`` (cleared first: a resumed run
    reloads the buffer from its checkpoint, so files left by a crashed process are
    scratch) and the store to ``run_dir/feedback``.

    Args:
        env_id: the task.
        sac_cfg: SAC hyperparameters.
        fb_cfg: the reward-model schedule; the run is ``fb_cfg.run_length()`` env steps
            long (random + exploration + ``schedule.learning_steps``).
        run_dir: the run's folder.
        seed: seeds envs, networks and the teacher.
        teacher: a teacher object (e.g. a human teacher); by default the scripted preset
            ``fb_cfg.queries.teacher`` (preference) or the scalar oracle.
        prior_data: an external sub-optimal dataset (the transfer experiment's data of
            another task of the same robot), checked against the env here.
        device: where the agent, the reward model and the agent buffer live
            (:func:`~sdp_torchrl.utils.resolve_device`; None: torch's default device).
            The envs, the query pool and the feedback store stay on the CPU.
        reward_model, agent, buffer, pool, store: parts to use instead of the ones built
            from the configs. Each must match the env and the configs: the reward model
            reads the env's observation and action, the buffer holds ``fb_cfg.run_length()`` rows,
            the pool draws ``fb_cfg.queries.segment_length`` segments.
        make_agent: builds the agent when none is given,
            ``(sac_cfg, obs_dim, action_spec, reward_model, device) -> agent`` (Deep
            TAMER's greedy actor instead of SAC).
        make_reward_loss: builds the reward loss, ``(reward_model) -> loss``; None: the
            feedback kind's (SURF's semi-supervised loss instead).

    Returns:
        The parts, for :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`.

    Examples:
        >>> import tempfile
        >>> from sdp_torchrl.agents import SACConfig
        >>> from sdp_torchrl.loop import FeedbackConfig, build_parts
        >>> fb = FeedbackConfig().override(
        ...     schedule={"random_steps": 500, "unsup_steps": 0, "learning_steps": 500})
        >>> parts = build_parts("dmc:pendulum-swingup", SACConfig(hidden_sizes=(8,)), fb,
        ...                     tempfile.mkdtemp())
        >>> parts.buffer.storage.max_size, parts.kind.name
        (1000, 'preference')
    """
    # First: a CUDA device that is not there fails before any env or network is built.
    device = resolve_device(device)
    torch.manual_seed(seed)
    run_dir = Path(run_dir)
    total_steps = fb_cfg.run_length()
    env = make_env(env_id, seed=seed)
    eval_env = make_env(env_id, seed=seed + 10_000)
    if prior_data is not None:
        # Fail before any training: another robot's data is rejected here, another task of
        # the same robot is accepted.
        check_compatible(prior_data, env)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    rm = fb_cfg.reward_model
    start_activation = (fb_cfg.sdp.pretrain_activation if fb_cfg.sdp.enabled
                        else rm.feedback_activation)
    if reward_model is None:
        reward_model = RewardEnsemble(
            obs_dim, act_dim, num_members=rm.num_members, hidden_sizes=rm.hidden_sizes,
            output_activation=start_activation, device=device)
    # Every online transition carries r̂(s, a) of the model at the step it was taken,
    # written to each collected batch at once (the trainer's _postproc): the model changes
    # only between batches (sessions and pre-training run at batch boundaries).
    labeller = LearnedReward(reward_model, per_step=False)
    env.append_transform(labeller)
    if agent is None:
        agent = make_agent(sac_cfg, obs_dim, env.action_spec, reward_model, device)
    if buffer is None:
        shutil.rmtree(run_dir / "buffer_storage", ignore_errors=True)
        buffer = make_agent_buffer(total_steps, sac_cfg.batch_size,
                                   scratch_dir=run_dir / "buffer_storage", device=device)
    if pool is None:
        pool = QueryPool(fb_cfg.queries.pool_episodes * env.task.episode_length,
                         segment_length=fb_cfg.queries.segment_length, seed=seed)
    if store is None:
        store = FeedbackStore(run_dir / "feedback")
    kind = feedback_kind(fb_cfg.queries.kind)
    if teacher is None:
        teacher = kind.default_teacher(fb_cfg.queries.teacher, fb_cfg.queries.segment_length, seed)
    check_teacher(teacher, kind)
    reward_loss = (make_reward_loss or kind.reward_loss)(reward_model)
    reward_optim = adam(reward_model.parameters(), rm.lr, (0.9, 0.999))
    return TrainerParts(env=env, eval_env=eval_env, labeller=labeller,
                        reward_model=reward_model, agent=agent, buffer=buffer, pool=pool,
                        store=store, teacher=teacher, reward_loss=reward_loss,
                        reward_optim=reward_optim, kind=kind, seed=seed, device=device,
                        prior_data=prior_data)
