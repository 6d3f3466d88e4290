"""SAC actor, critics, loss and optimisers built from a :class:`SACConfig`."""

from __future__ import annotations

import contextlib

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from sdp_torchrl.agents._config import SACConfig
from sdp_torchrl.agents._plain_sac import sac_losses
from sdp_torchrl.utils import resolve_device

#: ``SACConfig.activation`` -> the hidden layers' module class.
ACTIVATION_CLASSES: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": nn.Tanh}


def adam(params, lr: float, betas: tuple[float, float]) -> torch.optim.Adam:
    """Adam with the fused kernel: one kernel for all parameters instead of a Python loop
    over them; on one CPU thread it cut a SAC update (2x256, batch 128) by about 10%
    (0.9 ms against 2.9 ms per optimiser step). Same update rule as the default Adam."""
    return torch.optim.Adam(list(params), lr=lr, betas=betas, fused=True)


class BoundedNormalParams(nn.Module):
    """Splits a network output into ``loc`` and ``scale`` with a bounded log-std.

    The log-std is squashed by tanh into ``[low, high]``, as in the SAC used by BPref/PEBBLE
    (log-std bounds [-5, 2]); TorchRL's softplus mapping has no upper bound.
    """

    def __init__(self, low: float, high: float) -> None:
        super().__init__()
        self.low, self.high = low, high

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, log_std = x.chunk(2, dim=-1)
        log_std = self.low + 0.5 * (self.high - self.low) * (torch.tanh(log_std) + 1.0)
        return loc, log_std.exp()


def make_actor(cfg: SACConfig, obs_dim: int, action_spec: TensorSpec,
               device: str | torch.device | None = None) -> ProbabilisticActor:
    """A tanh-Gaussian actor reading ``"observation"`` and writing ``"action"``, on
    ``device`` (None: torch's default device, the CPU unless set); ``cfg.actor_scale``
    picks the std parametrisation and ``cfg.activation`` the hidden activation."""
    device = resolve_device(device)
    act_dim = action_spec.shape[-1]
    params = (BoundedNormalParams(*cfg.log_std_bounds) if cfg.actor_scale == "bounded_tanh"
              else NormalParamExtractor(scale_mapping="biased_softplus_1.0"))
    net = nn.Sequential(
        MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(cfg.hidden_sizes),
            activation_class=ACTIVATION_CLASSES[cfg.activation], device=device),
        params,
    )
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    # The bounds are plain distribution kwargs, not buffers, so a later .to() would not move
    # them: put them on the actor's device now (TanhNormal would otherwise copy them there
    # at every call).
    space = action_spec.space
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": space.low.to(device), "high": space.high.to(device),
                             "tanh_loc": False},
        return_log_prob=False,
    )


def make_qvalue(cfg: SACConfig, obs_dim: int, act_dim: int,
                device: str | torch.device | None = None) -> ValueOperator:
    """A Q(s, a) critic reading ``("observation", "action")``, on ``device`` (None: torch's default device, the CPU unless set)."""
    net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(cfg.hidden_sizes),
              activation_class=ACTIVATION_CLASSES[cfg.activation], device=resolve_device(device))
    return ValueOperator(net, in_keys=["observation", "action"])


class SACAgent:
    """SAC (Haarnoja et al., 2018) as the paper and PEBBLE run it, on TorchRL's ``SACLoss``.

    Holds the actor, two critics with their targets, the learnable temperature and one Adam
    per group. :meth:`update` takes one gradient step; the critic targets move every
    ``cfg.target_update_freq`` steps and the actor every ``cfg.actor_update_freq`` steps.

    Args:
        cfg: hyperparameters.
        obs_dim: size of the flat ``"observation"``.
        action_spec: the env's action spec (bounds of the tanh squashing).
        reward_key: the reward entry the critic's target reads, under ``"next"``:
            ``"reward"`` for the oracle, ``"learned_reward"`` for feedback runs.
        autocast_bf16: run the forward passes under bfloat16 autocast (about 1.3x on CPUs
            with AVX-512 BF16; off by default).
        device: where the networks, the temperature, the targets and the optimiser states
            live (:func:`~sdp_torchrl.utils.resolve_device`: ``"auto"``, ``"cpu"``,
            ``"cuda"``...; None: torch's default device, the CPU unless set). Batches given to :meth:`update` must be there
            too: a replay buffer built with the same device samples them there.

    Examples:
        >>> from sdp_torchrl import make_env
        >>> from sdp_torchrl.agents import SACAgent, sac_preset
        >>> env = make_env("dmc:cartpole-swingup")
        >>> agent = SACAgent(sac_preset("dmc:cartpole-swingup", scale="cpu"), 5, env.action_spec)
        >>> batch = env.rollout(8, agent.actor)
        >>> sorted(agent.update(batch.reshape(-1)).keys())[:2]
        ['alpha', 'entropy']
    """

    def __init__(
        self,
        cfg: SACConfig,
        obs_dim: int,
        action_spec: TensorSpec,
        *,
        reward_key: str = "reward",
        autocast_bf16: bool = False,
        device: str | torch.device | None = None,
    ) -> None:
        self.cfg = cfg
        self.obs_dim = obs_dim
        self.action_spec = action_spec
        self.autocast_bf16 = autocast_bf16
        self.device = resolve_device(device)
        self.actor = make_actor(cfg, obs_dim, action_spec, self.device)
        self.qvalue = make_qvalue(cfg, obs_dim, action_spec.shape[-1], self.device)
        # Initialise lazy shapes and check the modules once on a fake input.
        with torch.no_grad():
            fake = TensorDict({"observation": torch.zeros(1, obs_dim)}, [1], device=self.device)
            self.actor(fake)
            self.qvalue(fake)
        # SACLoss places log_alpha, alpha_init and the target entropy on the device of the
        # networks' parameters, so every optimiser below holds parameters of one device (the
        # fused Adam kernel needs that).
        self.loss = SACLoss(
            self.actor,
            self.qvalue,
            num_qvalue_nets=2,
            loss_function=cfg.critic_loss,
            alpha_init=cfg.init_temperature,
            action_spec=action_spec,
            delay_qvalue=True,
        )
        # device: the estimator's gamma buffer is made on torch's default device otherwise.
        self.loss.make_value_estimator(gamma=cfg.gamma, device=self.device)
        self.reward_key = reward_key
        self.loss.set_keys(reward=reward_key)
        self.target_updater = SoftUpdate(self.loss, tau=cfg.tau)
        self.actor_optim = adam(self.loss.actor_network_params.values(True, True),
                                cfg.actor_lr, cfg.actor_betas)
        self.critic_optim = adam(self.loss.qvalue_network_params.values(True, True),
                                 cfg.critic_lr, cfg.critic_betas)
        self.alpha_optim = adam([self.loss.log_alpha], cfg.alpha_lr, cfg.alpha_betas)
        # The hot path (agents/_plain_sac.py) reads the same parameters as the loss module.
        self._actor_net = self.actor.module[0].module
        space = action_spec.space
        unit = bool(((space.low == -1) & (space.high == 1)).all())
        self._low, self._high = ((None, None) if unit else
                                 (space.low.to(self.device), space.high.to(self.device)))
        self.num_updates = 0

    def _autocast(self):
        if self.autocast_bf16:
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def update(self, batch: TensorDictBase) -> TensorDictBase:
        """One SAC gradient step on ``batch``; returns detached metrics.

        The losses are SACLoss's, computed on plain tensors (:func:`sac_losses`, tested
        against SACLoss). Each loss is detached from what it must not move (the actor loss
        sees frozen critics, the temperature loss a frozen log-prob), so one backward on the
        sum feeds all three optimisers without cross-talk.
        """
        with self._autocast():
            out = sac_losses(self._actor_net, self.loss.qvalue_network_params,
                             self.loss.target_qvalue_network_params, self.loss.log_alpha,
                             batch, reward_key=self.reward_key, gamma=self.cfg.gamma,
                             target_entropy=self.loss.target_entropy, low=self._low,
                             high=self._high, loss_function=self.cfg.critic_loss,
                             activation=self.cfg.activation)
        step_actor = self.num_updates % self.cfg.actor_update_freq == 0
        loss = out["loss_qvalue"]
        if step_actor:
            loss = loss + out["loss_actor"] + out["loss_alpha"]
        self.actor_optim.zero_grad(set_to_none=True)
        self.critic_optim.zero_grad(set_to_none=True)
        self.alpha_optim.zero_grad(set_to_none=True)
        loss.backward()
        self.critic_optim.step()
        if step_actor:
            self.actor_optim.step()
            self.alpha_optim.step()
        self.num_updates += 1
        if self.num_updates % self.cfg.target_update_freq == 0:
            self.target_updater.step()
        return TensorDict({k: v.detach() for k, v in out.items()}, [])

    def set_reward_key(self, key: str) -> None:
        """Points the critic's target at another reward entry under ``"next"`` (PEBBLE's
        exploration trains on ``"intrinsic_reward"``, then on ``"learned_reward"``)."""
        self.reward_key = key
        self.loss.set_keys(reward=key)

    def reset_critic(self) -> None:
        """Re-initialises both critics and their targets (PEBBLE's critic reset)."""
        params = self.loss.qvalue_network_params
        act_dim = self.action_spec.shape[-1]
        fake = TensorDict({"observation": torch.zeros(1, self.obs_dim),
                           "action": torch.zeros(1, act_dim)}, [1], device=self.device)
        with torch.no_grad():
            # One fresh network per critic, so the critics stay independent draws.
            for i in range(params.batch_size[0]):
                member = make_qvalue(self.cfg, self.obs_dim, act_dim, self.device)
                member(fake)
                params[i].update_(TensorDict.from_module(member))
            self.loss.target_qvalue_network_params.update_(params)
        self.critic_optim.state.clear()

    def state_dict(self) -> dict:
        """Everything needed to resume: networks, temperature, optimisers, update count.

        Tensors stay on the agent's device; :meth:`load_state_dict` copies them onto the
        loading agent's device, so a state saved on a GPU resumes on a CPU and vice versa
        (load the file with ``torch.load(..., map_location="cpu")`` where there is no GPU).
        """
        return {
            "loss": self.loss.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "alpha_optim": self.alpha_optim.state_dict(),
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restores what :meth:`state_dict` returned, whatever device it was saved from.

        Module weights are copied into this agent's parameters and optimiser states are
        cast to their parameters' device (torch's ``Optimizer.load_state_dict``), so
        nothing leaves :attr:`device`.

        Args:
            state: a :meth:`state_dict`, possibly loaded onto another device.
        """
        self.loss.load_state_dict(state["loss"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.alpha_optim.load_state_dict(state["alpha_optim"])
        self.num_updates = state["num_updates"]
