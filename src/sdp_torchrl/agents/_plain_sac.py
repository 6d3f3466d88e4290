"""SACLoss's v2 losses computed on plain tensors: the agent's hot path.

TorchRL's :class:`~torchrl.objectives.SACLoss` spends most of a 2x256 update on per-call
plumbing (TensorDict copies, ``to_module`` swaps, a vmap over the critics). These functions
compute the same three losses from the same parameters (the loss module's stacked critic
and target tensors, the actor module's own parameters, ``log_alpha``) with one batched
matmul per critic layer, drawing the same samples in the same order. ``SACLoss`` stays the
agent's module of record (keys, state dict, MRN's functional critics); a test checks the
two against each other, losses and gradients.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torch import nn

_LOG2 = math.log(2.0)


def stacked_layers(params: TensorDictBase) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """``[(weight [N, out, in], bias [N, out]), ...]`` of stacked MLP critics, in layer
    order, from SACLoss's ``qvalue_network_params`` (or their targets)."""
    module = params.get("module")
    return [(module.get(k).get("weight"), module.get(k).get("bias"))
            for k in sorted(module.keys(), key=int)]


_ACTIVATIONS = {"relu": torch.relu, "tanh": torch.tanh}


def critics(layers: list[tuple[torch.Tensor, torch.Tensor]], x: torch.Tensor,
            detach: bool = False, activation: str = "relu") -> torch.Tensor:
    """``N`` MLP critics with ``activation`` (``"relu"`` or ``"tanh"``) between layers, on
    a shared input ``[B, in]``: returns ``[N, B]``."""
    act = _ACTIVATIONS[activation]
    last = len(layers) - 1
    h = x
    for i, (w, b) in enumerate(layers):
        if detach:
            w, b = w.detach(), b.detach()
        if h.dim() == 2:
            # The shared input is one GEMM against every critic's weights side by side
            # ([B, in] @ [in, N*out]); broadcast into baddbmm it runs slower on CPU.
            n, out = w.shape[0], w.shape[1]
            h = torch.addmm(b.reshape(-1), h, w.transpose(1, 2).transpose(0, 1).reshape(
                w.shape[2], n * out)).view(h.shape[0], n, out).transpose(0, 1)
        else:
            h = torch.baddbmm(b.unsqueeze(1), h, w.transpose(1, 2))
        if i < last:
            h = act(h)
    return h.squeeze(-1)


def tanh_normal_rsample(loc: torch.Tensor, scale: torch.Tensor, low: torch.Tensor | None,
                        high: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """A reparametrised tanh-Gaussian action and its log-probability, as TorchRL's
    ``TanhNormal.rsample_and_log_prob``: the same normal draw, scored at the pre-tanh value.
    Bounds other than [-1, 1] add the affine map and its log-determinant; None for both
    means [-1, 1] (decided once by the caller: comparing the bounds here would sync the
    device twice per update)."""
    eps = torch.empty_like(loc).normal_()
    x = loc + eps * scale
    log_prob = (-((x - loc) ** 2) / (2 * scale**2) - scale.log() - 0.5 * math.log(2 * math.pi))
    log_prob = log_prob - 2.0 * (_LOG2 - x - F.softplus(-2.0 * x))
    lim = 1.0 - torch.finfo(x.dtype).resolution  # TorchRL's safe tanh bound
    y = torch.tanh(x).clamp(-lim, lim)
    if low is not None:
        half = (high - low) / 2
        y = y * half + (high + low) / 2
        log_prob = log_prob - half.abs().log()
    return y, log_prob.sum(-1)


def sac_losses(
    actor_net: nn.Module,
    qvalue_params: TensorDictBase,
    target_params: TensorDictBase,
    log_alpha: torch.Tensor,
    batch: TensorDictBase,
    *,
    reward_key: str,
    gamma: float,
    target_entropy: torch.Tensor | float,
    low: torch.Tensor | None = None,
    high: torch.Tensor | None = None,
    loss_function: str = "l2",
    activation: str = "relu",
) -> dict[str, torch.Tensor]:
    """SAC v2's critic, actor and temperature losses for one batch, as ``SACLoss`` computes
    them (TD(0) target on ``("next", reward_key)`` and ``("next", "terminated")``; the
    critic loss summed over critics, averaged over the batch). ``activation`` is the
    critics' hidden activation (the actor network carries its own).

    Returns:
        ``loss_qvalue``, ``loss_actor``, ``loss_alpha`` (with gradients), ``alpha`` and
        ``entropy`` (detached).
    """
    obs, action = batch.get("observation"), batch.get("action")
    nxt = batch.get("next")
    reward = nxt.get(reward_key).reshape(-1)
    live = ~nxt.get("terminated").reshape(-1)
    alpha = log_alpha.detach().exp()
    layers = stacked_layers(qvalue_params)
    with torch.no_grad():  # the target: next actions from the current actor
        loc, scale = actor_net(nxt.get("observation"))
        next_action, next_log_prob = tanh_normal_rsample(loc, scale, low, high)
        next_q = critics(stacked_layers(target_params), torch.cat([nxt.get("observation"),
                                                                   next_action], -1),
                         activation=activation)
        value = (next_q - alpha * next_log_prob).min(0).values
        target = reward + gamma * live * value
    q = critics(layers, torch.cat([obs, action], -1), activation=activation)
    distance = F.mse_loss if loss_function == "l2" else F.smooth_l1_loss
    loss_qvalue = distance(q, target.expand_as(q), reduction="none").sum(0).mean()
    loc, scale = actor_net(obs)
    new_action, log_prob = tanh_normal_rsample(loc, scale, low, high)
    q_pi = critics(layers, torch.cat([obs, new_action], -1), detach=True,
                   activation=activation).min(0).values
    loss_actor = (alpha * log_prob - q_pi).mean()
    loss_alpha = (-log_alpha * (log_prob.detach() + target_entropy)).mean()
    return {"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha,
            "alpha": alpha, "entropy": -log_prob.detach().mean()}
