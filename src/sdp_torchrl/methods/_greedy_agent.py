"""Deep TAMER's actor: continuous actions chosen greedily on the learned reward, with no
critic (the paper's appendix "Deep TAMER", adjustment 4)."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import TensorSpec
from torchrl.modules.distributions.utils import rsample_and_log_prob

from sdp_torchrl.agents import SACConfig, adam, make_actor
from sdp_torchrl.rewards import LEARNED_REWARD, RewardEnsemble
from sdp_torchrl.utils import resolve_device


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
