"""MRN (Liu et al., 2022): Meta-Reward-Net, the reward model learnt through the critic.

Every ``meta_steps`` env steps MRN solves a one-step bi-level problem. The inner level
gives a functional copy of the critics one SGD step on the TD loss whose reward is
r̂_φ(s, a), keeping the graph: θ'(φ) = θ − lr·∇_θ L_TD(θ, φ). The outer level scores each
labelled segment by Σ_t Q_θ'(s_t, a_t), takes PEBBLE's Bradley-Terry cross-entropy
against the teacher's labels, and steps the reward model on its gradient, which reaches φ
only through θ'. The real critics, their targets, the actor and α never move.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SACLoss
from torchrl.objectives.sac import compute_rsample_log_prob

from sdp_torchrl.envs import get_task
from sdp_torchrl.loop import HumanInTheLoopTrainer
from sdp_torchrl.rewards import BradleyTerryLoss
from sdp_torchrl.training import stopwatch
from sdp_torchrl.utils import override_fields

QReduction = Literal["mean", "min"]
Q_REDUCTIONS: tuple[str, ...] = ("mean", "min")

# tab:baseline_hyperparameters, "Meta Steps": every other task uses 5000.
MRN_META_STEPS: dict[str, int] = {"walker-walk": 1_000, "quadruped-walk": 3_000,
                                  "door-open": 10_000}
DEFAULT_META_STEPS = 5_000


@dataclass(frozen=True)
class MRNConfig:
    """MRN's values (``tab:baseline_hyperparameters``) and this implementation's choices.

    Attributes:
        meta_steps: env steps between meta updates (the paper's "Meta Steps").
        inner_lr: learning rate of the inner, differentiable SGD step on the critics;
            None means the critic's own learning rate (``SACConfig.critic_lr``).
        q_reduction: how a segment step's score combines the two updated critics,
            ``"mean"`` (default: both critics' gradients reach φ) or ``"min"`` (the
            pessimistic value SAC's target uses).
        outer_batch_size: labelled pairs per meta update; None means the reward model's
            batch (``RewardModelConfig.batch_size``), all pairs when fewer are stored.
    """

    meta_steps: int = DEFAULT_META_STEPS
    inner_lr: float | None = None
    q_reduction: QReduction = "mean"
    outer_batch_size: int | None = None

    def __post_init__(self) -> None:
        if self.meta_steps <= 0:
            raise ValueError(f"meta_steps must be positive, got {self.meta_steps}.")
        if self.inner_lr is not None and self.inner_lr < 0:
            raise ValueError(f"inner_lr must be >= 0 or None, got {self.inner_lr}.")
        if self.q_reduction not in Q_REDUCTIONS:
            raise ValueError(f"q_reduction must be one of {Q_REDUCTIONS}, got {self.q_reduction!r}.")
        if self.outer_batch_size is not None and self.outer_batch_size <= 0:
            raise ValueError(f"outer_batch_size must be positive or None, got {self.outer_batch_size}.")

    def override(self, **changes: Any) -> MRNConfig:
        return override_fields(self, "MRN config", changes)


def mrn_preset(env_id: str, scale: str = "paper") -> MRNConfig:
    """MRN's config for one task: its meta steps from ``tab:baseline_hyperparameters``.

    The ``cpu`` scale keeps the paper's meta steps: they count env steps, which that scale
    does not compress (it only makes feedback sessions more frequent).

    Args:
        env_id: a task id, e.g. ``"dmc:walker-walk"``.
        scale: ``"paper"`` or ``"cpu"``.

    Examples:
        >>> mrn_preset("dmc:walker-walk").meta_steps
        1000
        >>> mrn_preset("dmc:cheetah-run", "cpu").meta_steps
        5000
    """
    if scale not in ("paper", "cpu"):
        raise ValueError(f"Unknown scale {scale!r}; choose 'paper' or 'cpu'.")
    name = get_task(env_id).short_name
    return MRNConfig(meta_steps=MRN_META_STEPS.get(name, DEFAULT_META_STEPS))


def _evaluate_critics(loss_module: SACLoss, qvalue_params: TensorDictBase,
                      observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Q of every critic in ``qvalue_params`` (stacked along dim 0): ``[C, *batch]``.

    A plain loop with ``to_module``, not SACLoss's vmap: the parameters here carry the
    inner step's graph, and a loop over two critics keeps that path easy to follow.
    """
    net = loss_module.qvalue_network
    td = TensorDict(observation=observation, action=action, batch_size=observation.shape[:-1])
    values = []
    for i in range(qvalue_params.batch_size[0]):
        with qvalue_params[i].to_module(net):
            values.append(net(td.clone(False)).get(loss_module.tensor_keys.state_action_value))
    return torch.stack(values).squeeze(-1)


@torch.no_grad()
def soft_td_target_value(loss_module: SACLoss, batch: TensorDictBase) -> torch.Tensor:
    """SAC's bootstrap value ``γ·(1 − terminated)·[min_i Q̄_i(s', a') − α·log π(a'|s')]``.

    As ``SACLoss`` computes it (v2): ``a' ~ π(·|s')`` from the current actor, the target
    critics, the current α, all without gradient. The reward is left out, so that the
    caller can add r̂_φ(s, a) with its graph.

    Args:
        loss_module: the agent's ``SACLoss`` (actor, target critics, ``log_alpha``, γ).
        batch: transitions of batch ``[B]`` with ``("next", observation)`` and
            ``("next", terminated)``.

    Returns:
        ``[B]``.
    """
    keys = loss_module.tensor_keys
    nxt = batch.get("next")
    next_obs = nxt.get("observation")
    actor = loss_module.actor_network
    with set_exploration_type(ExplorationType.RANDOM), \
            loss_module.actor_network_params.to_module(actor):
        dist = actor.get_dist(TensorDict(observation=next_obs, batch_size=next_obs.shape[:-1]))
        # SACLoss's own draw, so that one seed gives both the same a' and log π(a'|s').
        next_action, log_prob = compute_rsample_log_prob(dist)
    q = _evaluate_critics(loss_module, loss_module.target_qvalue_network_params, next_obs,
                          next_action)  # [C, B]
    # SACAgent sets no alpha bounds, so α is exp(log α) as SACLoss uses it.
    alpha = loss_module.log_alpha.exp()
    next_value = (q - alpha * log_prob.reshape(q.shape[1:])).min(0).values
    terminated = nxt.get(keys.terminated, None)
    if terminated is None:
        terminated = nxt.get(keys.done)
    not_terminated = (~terminated.reshape(next_value.shape)).to(next_value.dtype)
    return loss_module.value_estimator.gamma * not_terminated * next_value


def critic_td_loss(loss_module: SACLoss, qvalue_params: TensorDictBase,
                   batch: TensorDictBase, reward: torch.Tensor) -> torch.Tensor:
    """SACLoss's critic loss with an explicit reward: ``Σ_i mean_B (Q_i(s, a) − y)²``.

    ``y = reward + soft_td_target_value(...)``; its bootstrap part has no gradient, the
    reward keeps whatever graph it has (MRN's r̂_φ).

    Args:
        loss_module: the agent's ``SACLoss``.
        qvalue_params: critic parameters stacked along dim 0 (the real ones or a copy).
        batch: transitions of batch ``[B]``.
        reward: ``[B]``, the reward of ``(s, a)``.

    Returns:
        A scalar.
    """
    target = reward.reshape(-1) + soft_td_target_value(loss_module, batch)
    q = _evaluate_critics(loss_module, qvalue_params, batch.get("observation"),
                          batch.get("action"))  # [C, B]
    # loss_function="l2": squared error, summed over critics and averaged over the batch.
    return (q - target).pow(2).mean(-1).sum(0)


def inner_critic_step(loss_module: SACLoss, reward_model: nn.Module, batch: TensorDictBase,
                      lr: float) -> TensorDictBase:
    """MRN's inner level: θ' = θ − lr·∇_θ L_TD(θ, φ), differentiable in φ.

    θ is a detached copy of ``loss_module.qvalue_network_params``, so the real critics are
    neither modified nor reached by any later gradient. The TD reward is the ensemble mean
    r̂_φ(s, a), recomputed with its graph (the buffer's stored reward has none).

    Args:
        loss_module: the agent's ``SACLoss``.
        reward_model: a module with ``member_rewards(observation, action) -> [*batch, M]``.
        batch: agent transitions of batch ``[B]``.
        lr: the inner SGD learning rate.

    Returns:
        θ', stacked like ``qvalue_network_params`` (batch ``[C]``), with a graph to φ.
    """
    theta = loss_module.qvalue_network_params.detach().clone()
    keys = list(theta.keys(True, True))
    outer_grad = torch.is_grad_enabled()
    # θ' is defined by a gradient, so it needs grad mode even when the caller only wants
    # the outer loss's value (e.g. under torch.no_grad for finite differences).
    with torch.enable_grad():
        leaves = [theta.get(k).requires_grad_() for k in keys]
        reward = reward_model.member_rewards(batch.get("observation"),
                                             batch.get("action")).mean(-1)
        loss = critic_td_loss(loss_module, theta, batch, reward)
        # create_graph: the outer loss differentiates through this gradient, into φ.
        grads = torch.autograd.grad(loss, leaves, create_graph=outer_grad)
    theta_prime = theta.empty(recurse=True)
    for key, leaf, grad in zip(keys, leaves, grads, strict=True):
        theta_prime.set(key, leaf - lr * grad)
    return theta_prime


class _UpdatedCriticScore:
    """Q_θ' as a one-member "reward model", so BradleyTerryLoss sums it over segments."""

    def __init__(self, loss_module: SACLoss, qvalue_params: TensorDictBase,
                 q_reduction: QReduction) -> None:
        self.loss_module, self.qvalue_params, self.q_reduction = loss_module, qvalue_params, q_reduction
        self.in_keys = list(loss_module.qvalue_network.in_keys)

    def member_rewards(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        q = _evaluate_critics(self.loss_module, self.qvalue_params, observation, action)
        q = q.mean(0) if self.q_reduction == "mean" else q.min(0).values
        return q.unsqueeze(-1)


def mrn_outer_loss(loss_module: SACLoss, reward_model: nn.Module, batch: TensorDictBase,
                   pairs: TensorDictBase, *, inner_lr: float,
                   q_reduction: QReduction = "mean") -> TensorDictBase:
    """MRN's outer loss: Bradley-Terry on Σ_t Q_θ'(s_t, a_t), with θ' from the inner step.

    The cross-entropy is :class:`~sdp_torchrl.rewards.BradleyTerryLoss`'s (soft labels,
    ties at 0.5, masked pairs dropped) with the segment return replaced by the summed Q of
    the updated critics. Its gradient reaches φ only through θ', so ``inner_lr=0`` gives a
    zero gradient.

    Args:
        loss_module: the agent's ``SACLoss``.
        reward_model: the reward ensemble r̂_φ.
        batch: agent transitions of batch ``[B]`` for the inner step.
        pairs: labelled pairs of batch ``[N]`` (``segment_0``, ``segment_1``, ``label``,
            optional ``mask``), as ``FeedbackStore.training_set("preference")`` gives.
        inner_lr: the inner SGD learning rate.
        q_reduction: ``"mean"`` or ``"min"`` over the two critics.

    Returns:
        BradleyTerryLoss's output: ``loss_reward`` (with graph), ``accuracy``,
        ``logit_gap``, ``num_queries``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl import make_env
        >>> from sdp_torchrl.agents import SACAgent, sac_preset
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> env = make_env("dmc:cartpole-swingup")
        >>> cfg = sac_preset("dmc:cartpole-swingup", scale="cpu").override(hidden_sizes=(8,))
        >>> agent = SACAgent(cfg, 5, env.action_spec, reward_key="learned_reward")
        >>> model = RewardEnsemble(5, 1, hidden_sizes=(8,))
        >>> batch = env.rollout(6, agent.actor).reshape(-1)
        >>> seg = lambda: TensorDict(observation=torch.randn(3, 4, 5),
        ...                          action=torch.rand(3, 4, 1) * 2 - 1, batch_size=[3, 4])
        >>> pairs = TensorDict(segment_0=seg(), segment_1=seg(),
        ...                    label=torch.tensor([1., 0., .5]), batch_size=[3])
        >>> out = mrn_outer_loss(agent.loss, model, batch, pairs, inner_lr=1e-3)
        >>> out["loss_reward"].requires_grad
        True
    """
    if q_reduction not in Q_REDUCTIONS:
        raise ValueError(f"q_reduction must be one of {Q_REDUCTIONS}, got {q_reduction!r}.")
    theta_prime = inner_critic_step(loss_module, reward_model, batch, inner_lr)
    return BradleyTerryLoss(_UpdatedCriticScore(loss_module, theta_prime, q_reduction))(pairs)


def meta_update(loss_module: SACLoss, reward_model: nn.Module,
                reward_optim: torch.optim.Optimizer, batch: TensorDictBase,
                pairs: TensorDictBase, *, inner_lr: float,
                q_reduction: QReduction = "mean") -> dict[str, float]:
    """One MRN meta update: the outer loss's gradient into φ, one ``reward_optim`` step.

    Gradients are taken with ``torch.autograd.grad`` w.r.t. the optimiser's parameters
    only, so nothing accumulates in the agent's ``.grad`` fields and the agent's
    parameters are unchanged.

    Args:
        loss_module: the agent's ``SACLoss``.
        reward_model: the reward ensemble r̂_φ.
        reward_optim: the optimiser over the reward model's parameters.
        batch: agent transitions of batch ``[B]`` for the inner step.
        pairs: labelled pairs of batch ``[N]``.
        inner_lr: the inner SGD learning rate.
        q_reduction: ``"mean"`` or ``"min"`` over the two critics.

    Returns:
        ``{"outer_loss", "accuracy"}`` (floats; accuracy NaN without decisive labels).
    """
    out = mrn_outer_loss(loss_module, reward_model, batch, pairs, inner_lr=inner_lr,
                         q_reduction=q_reduction)
    params = [p for group in reward_optim.param_groups for p in group["params"]
              if p.requires_grad]
    grads = torch.autograd.grad(out["loss_reward"], params, allow_unused=True)
    reward_optim.zero_grad(set_to_none=True)
    for p, g in zip(params, grads, strict=True):
        p.grad = torch.zeros_like(p) if g is None else g
    reward_optim.step()
    return {"outer_loss": float(out["loss_reward"].detach()),
            "accuracy": float(out["accuracy"])}


class MRNTrainer(HumanInTheLoopTrainer):
    """PEBBLE (or SDP + PEBBLE) with MRN's meta update of the reward model.

    Only :meth:`after_env_steps` changes: whenever the env step counter crosses a multiple
    of ``meta_steps`` and at least one preference label is stored, it runs
    :func:`meta_update` on one agent batch and up to ``outer_batch_size`` labelled pairs,
    then relabels the buffer so the agent trains on the updated reward. The usual
    Bradley-Terry fits after each feedback session still run. Logs ``mrn/outer_loss``,
    ``mrn/accuracy`` and ``mrn/meta_updates``.

    Args:
        *args, **kwargs: as :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`.
        method_cfg: MRN's schedule.
    """

    def __init__(self, *args: Any, method_cfg: MRNConfig | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method_cfg = method_cfg or MRNConfig()
        self.meta_updates = 0
        if self.cfg.queries.kind != "preference":
            raise ValueError(f"MRN learns from preferences, not {self.cfg.queries.kind!r} "
                             "feedback.")

    def after_env_steps(self, batch: TensorDictBase) -> None:
        every = self.method_cfg.meta_steps
        prev = self.step - batch.numel()
        if self.step // every > prev // every:
            self.meta_step()

    def meta_step(self) -> dict[str, float]:
        """One meta update now (if any label is stored); returns its metrics."""
        pairs = self.store.training_set("preference", keys=("observation", "action"))
        if len(pairs) == 0:
            return {}
        with stopwatch(self.timings, "mrn"):
            cfg = self.method_cfg
            size = min(len(pairs), cfg.outer_batch_size or self.cfg.reward_model.batch_size)
            # The store keeps labels on the CPU; the critics and r̂ run on the trainer's device.
            pairs = pairs[torch.randperm(len(pairs), generator=self.generator)[:size]]
            pairs = pairs.to(self.device)
            inner_lr = self.sac_cfg.critic_lr if cfg.inner_lr is None else cfg.inner_lr
            metrics = meta_update(self.agent.loss, self.reward_model, self.reward_optim,
                                  self.buffer.sample(), pairs, inner_lr=inner_lr,
                                  q_reduction=cfg.q_reduction)
            # The stored learned rewards came from the model before this step; the trainer's
            # relabel keeps the prior rows at r_min where an ablation says so.
            self._relabel()
            self.meta_updates += 1
        self.logger.log({"mrn/outer_loss": metrics["outer_loss"],
                         "mrn/accuracy": metrics["accuracy"],
                         "mrn/meta_updates": self.meta_updates}, self.step)
        return metrics

    def extra_state(self) -> dict[str, Any]:
        return {"meta_updates": self.meta_updates}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        self.meta_updates = int(state.get("meta_updates", 0))
