"""The learned reward r̂(s, a): an ensemble of MLPs evaluated in one vectorised call."""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import nn

from sdp_torchrl.utils import resolve_device

logger = logging.getLogger("sdp_torchrl.rewards")

# PEBBLE's reward nets use torch's default LeakyReLU slope.
_LEAKY_SLOPE = 0.01

_ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "tanh": torch.tanh,
    "leaky_relu": lambda x: F.leaky_relu(x, _LEAKY_SLOPE),
    "relu": F.relu,
    "sigmoid": torch.sigmoid,
    "identity": lambda x: x,
}
_HIDDEN_ACTIVATIONS = ("leaky_relu", "relu", "tanh")
_INPLACE_HIDDEN: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "leaky_relu": lambda x: F.leaky_relu_(x, _LEAKY_SLOPE),
    "relu": torch.relu_,
}
# Ranges are open intervals: tanh and sigmoid only approach their bounds.
_OUTPUT_RANGES: dict[str, tuple[float, float]] = {
    "tanh": (-1.0, 1.0),
    "sigmoid": (0.0, 1.0),
    "leaky_relu": (-math.inf, math.inf),
    "identity": (-math.inf, math.inf),
}

_SAVE_FORMAT = 1


def _check_name(name: str, allowed: Sequence[str], what: str) -> str:
    if name not in allowed:
        raise ValueError(f"Unknown {what} {name!r}; choose one of {sorted(allowed)}.")
    return name


class _EnsembleLinear(nn.Module):
    """``M`` independent linear layers stored as one stacked weight ``[M, in, out]``.

    Input ``[M, N, in]`` (or ``[N, in]``, shared by all members), output ``[M, N, out]``,
    computed by a single ``baddbmm`` (a shared input: one ``addmm`` against all members'
    weights side by side), so the ensemble costs one kernel per layer rather than one per
    member.
    """

    def __init__(self, num_members: int, in_features: int, out_features: int,
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        self.num_members = num_members
        self.in_features = in_features
        self.out_features = out_features
        self.weight = nn.Parameter(torch.empty(num_members, in_features, out_features,
                                               device=device))
        self.bias = nn.Parameter(torch.empty(num_members, 1, out_features, device=device))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        # nn.Linear's default, kaiming_uniform_(a=sqrt(5)) plus its bias rule, reduces to
        # U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for both; drawn per member so members differ.
        bound = 1.0 / math.sqrt(self.in_features) if self.in_features > 0 else 0.0
        with torch.no_grad():
            self.weight.uniform_(-bound, bound)
            self.bias.uniform_(-bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() == 2:
            # A shared input is one GEMM against the members' weights side by side,
            # [N, in] @ [in, M*out]: broadcasting it into baddbmm as a stride-0 batch runs
            # about 1.5x slower on CPU than this.
            out = torch.addmm(self.bias.transpose(0, 1).reshape(-1), x,
                              self.weight.transpose(0, 1).reshape(self.in_features, -1))
            return out.view(x.shape[0], self.num_members, self.out_features).transpose(0, 1)
        return torch.baddbmm(self.bias, x, self.weight)

    def forward_member(self, x: torch.Tensor, member: int) -> torch.Tensor:
        """One member's layer on ``[N, in]`` (the CPU inference path of the ensemble)."""
        return torch.addmm(self.bias[member, 0], x, self.weight[member])

    def extra_repr(self) -> str:
        return (f"num_members={self.num_members}, in_features={self.in_features}, "
                f"out_features={self.out_features}")


def ensemble_mean_std(members_first: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and std (``unbiased=False``) over the members of ``[M, N]`` rewards, each ``[N]``.

    Written as sums over the leading dimension: ``Tensor.std`` over a dimension of 3 costs
    about 20x more than these elementwise passes, a tenth of a whole relabel on CPU.
    """
    m = members_first.shape[0]
    mean = members_first.sum(0) / m
    dev = members_first - mean
    return mean, (dev * dev).sum(0).div_(m).sqrt_()


class RewardEnsemble(TensorDictModuleBase):
    """An ensemble of reward MLPs r̂(s, a), as a TensorDict module.

    Reads ``in_keys = [observation, action]``, concatenates them, and evaluates all members in
    one vectorised pass (stacked weights ``[M, in, out]``; the shared first layer is one GEMM
    against all members' weights side by side, the others one ``baddbmm`` each). CPU
    inference without autograd over more than one row instead runs one GEMM per member and
    layer over the whole batch, which is faster there (see :meth:`_per_member_chain`); set
    ``cpu_inference_per_member = False`` to keep the batched kernels. Writes, by position of
    ``out_keys``:

    1. the ensemble-mean reward, shape ``[*batch, 1]`` (the reward the agent reads);
    2. the standard deviation across members (``unbiased=False``, so 0 for ``M = 1``),
       shape ``[*batch, 1]`` (the disagreement used by query selection and RUNE);
    3. the per-member rewards, shape ``[*batch, M]``: members are the LAST dimension.

    Fewer than three ``out_keys`` may be given; the first ones are then written.
    Inputs may be standardised per dimension before the first layer
    (:meth:`set_input_standardization`; off by default, as in PEBBLE, whose nets read raw
    observations). Any batch shape works (``[B]`` transitions, ``[B, T]`` segments, ...).

    The defaults follow the paper's reward-model table (``tab:reward_model_hyperparameters``):
    4 hidden layers of 128 units with LeakyReLU. The ensemble size is not in that table; 3 is
    PEBBLE's default, which the paper builds on. The last-layer activation differs per phase
    in the table: tanh for SDP's pre-training phase, and for the human-in-the-loop phase
    leaky ReLU for the baselines and most SDP tasks (tanh for SDP on Hammer, Drawer-open and
    Walker-walk). Swap it with :meth:`set_output_activation`, which keeps the weights, logs
    the change and records it in :attr:`activation_history` (saved by :meth:`save`).

    Args:
        obs_dim: size of the observation vector (last dimension).
        action_dim: size of the action vector (last dimension).
        num_members: ensemble size ``M``.
        hidden_sizes: width of each hidden layer; ``()`` gives a linear model.
        activation: hidden activation, one of ``"leaky_relu"`` (slope 0.01, as in PEBBLE),
            ``"relu"``, ``"tanh"``.
        output_activation: last-layer activation, one of ``"tanh"``, ``"leaky_relu"``,
            ``"identity"``, ``"sigmoid"``.
        in_keys: the observation and action keys, in that order.
        out_keys: keys for the mean, std and per-member rewards (1 to 3 of them, by position).
        device: where the weights are created (:func:`~sdp_torchrl.utils.resolve_device`;
            None: torch's default device, the CPU unless set). Inputs must be on it; :func:`~sdp_torchrl.rewards.predict_reward`
            and :class:`~sdp_torchrl.rewards.LearnedReward` move them there.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=5, action_dim=2, num_members=3)
        >>> td = TensorDict(observation=torch.randn(4, 10, 5), action=torch.randn(4, 10, 2),
        ...                 batch_size=[4, 10])
        >>> td = model(td)
        >>> td["learned_reward"].shape, td["learned_reward_members"].shape
        (torch.Size([4, 10, 1]), torch.Size([4, 10, 3]))
        >>> model.set_output_activation("leaky_relu", reason="feedback phase")
        >>> model.output_activation
        'leaky_relu'
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        *,
        num_members: int = 3,
        hidden_sizes: Sequence[int] = (128, 128, 128, 128),
        activation: str = "leaky_relu",
        output_activation: str = "tanh",
        in_keys: Sequence[NestedKey] = ("observation", "action"),
        out_keys: Sequence[NestedKey] = (
            "learned_reward", "learned_reward_std", "learned_reward_members"),
        device: torch.device | str | None = None,
    ) -> None:
        super().__init__()
        if num_members < 1:
            raise ValueError(f"num_members must be >= 1, got {num_members}.")
        if len(in_keys) != 2:
            raise ValueError(f"in_keys must be [observation_key, action_key], got {in_keys!r}.")
        if not 1 <= len(out_keys) <= 3:
            raise ValueError(
                f"out_keys must hold 1 to 3 keys (mean, std, members), got {out_keys!r}.")
        _check_name(activation, _HIDDEN_ACTIVATIONS, "hidden activation")
        _check_name(output_activation, tuple(_OUTPUT_RANGES), "output activation")
        self.in_keys = list(in_keys)
        self.out_keys = list(out_keys)
        self.obs_dim = obs_dim
        self.action_dim = action_dim
        self.num_members = num_members
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        self.activation = activation
        self._output_activation = output_activation
        self.activation_history: list[tuple[str, str]] = [("init", output_activation)]
        # CPU inference runs one GEMM per member (see _per_member_chain); False forces the
        # batched kernels everywhere.
        self.cpu_inference_per_member = True

        sizes = (obs_dim + action_dim, *self.hidden_sizes, 1)
        device = resolve_device(device)
        # (x - loc) / scale on the concatenated input; identity until set. Buffers, so
        # checkpoints and state dicts carry them.
        self.register_buffer("input_loc", torch.zeros(sizes[0], device=device))
        self.register_buffer("input_scale", torch.ones(sizes[0], device=device))
        self._standardize = False
        self.layers = nn.ModuleList(
            _EnsembleLinear(num_members, n_in, n_out, device)
            for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)
        )

    @property
    def device(self) -> torch.device:
        """The device of the weights (where inputs must be)."""
        return self.layers[0].weight.device

    # ------------------------------------------------------------------ activations
    @property
    def output_activation(self) -> str:
        """The name of the current last-layer activation."""
        return self._output_activation

    def set_output_activation(self, name: str, *, reason: str = "") -> None:
        """Swaps the last-layer activation, keeping every weight.

        The paper's table prescribes a different last-layer activation per phase, so a run
        swaps it between SDP pre-training and the feedback phase. The swap is logged at INFO
        on the ``sdp_torchrl.rewards`` logger and appended to :attr:`activation_history`.

        Args:
            name: ``"tanh"``, ``"leaky_relu"``, ``"identity"`` or ``"sigmoid"``.
            reason: why (e.g. the phase); recorded in the history and the log line.
        """
        _check_name(name, tuple(_OUTPUT_RANGES), "output activation")
        old = self._output_activation
        self._output_activation = name
        self.activation_history.append((reason or "unspecified", name))
        logger.info("RewardEnsemble output activation %s -> %s (reason: %s)",
                    old, name, reason or "unspecified")

    def output_range(self, name: str | None = None) -> tuple[float, float]:
        """The open interval ``(low, high)`` of an output activation (default: the current)."""
        name = self._output_activation if name is None else name
        return _OUTPUT_RANGES[_check_name(name, tuple(_OUTPUT_RANGES), "output activation")]

    def check_r_min(self, r_min: float, name: str | None = None) -> None:
        """Fails early when the model cannot output ``r_min``.

        SDP regresses r̂ onto ``r_min``; with a bounded output (tanh, sigmoid) a target on or
        beyond a bound is only reached asymptotically, so the pre-training loss can never
        reach zero and the weights grow without limit. The paper's ``r_min = 0`` with tanh is
        fine.

        Args:
            r_min: the pseudo-label.
            name: the activation to check against (default: the current one).

        Raises:
            ValueError: if ``r_min`` is not finite or not strictly inside the open range.
        """
        name = self._output_activation if name is None else name
        low, high = self.output_range(name)
        if not (math.isfinite(r_min) and low < r_min < high):
            raise ValueError(
                f"r_min={r_min:g} is outside the open range ({low:g}, {high:g}) of the {name} "
                "output; rescale rewards or choose output_activation='identity'."
            )

    # ------------------------------------------------------------------ inputs
    def set_input_standardization(self, observation: torch.Tensor, action: torch.Tensor,
                                  *, min_scale: float = 1e-3) -> None:
        """Standardises every later input by these rows' per-dimension mean and std.

        The reward then reads ``((s, a) - mean) / std``. Raw cartpole observations mix
        ``cos θ`` (std 0.13 over random steps) with angular speed (std 1.5 rad/s), and a
        net fitted to a few labels leans on the input of larger scale
        (``results/archive/effect_bisection.md``, steps 19-21); standardising puts every dimension
        on the scale of the data the statistics come from.

        Args:
            observation: ``[N, obs_dim]`` rows, e.g. the run's random steps.
            action: ``[N, action_dim]``, the same rows' actions.
            min_scale: the smallest std used; a dimension that is constant over the rows
                (std 0) is divided by this instead.

        Raises:
            ValueError: on mismatched shapes, fewer than 2 rows or non-finite values.
        """
        if observation.dim() != 2 or action.dim() != 2:
            raise ValueError(f"expected rows [N, obs_dim] and [N, action_dim], got "
                             f"{tuple(observation.shape)} and {tuple(action.shape)}.")
        self._check_inputs(observation, action)
        x = torch.cat([observation, action], dim=-1).to(self.input_loc)
        if x.shape[0] < 2 or not torch.isfinite(x).all():
            raise ValueError(f"input standardisation needs at least 2 finite rows; got "
                             f"{x.shape[0]} rows, {int((~torch.isfinite(x)).sum())} non-finite values.")
        with torch.no_grad():
            self.input_loc.copy_(x.mean(0))
            self.input_scale.copy_(x.std(0).clamp_min(min_scale))
        self._standardize = True
        logger.info("RewardEnsemble inputs standardised over %d rows: mean %s, std %s",
                    x.shape[0], [round(v, 3) for v in self.input_loc.tolist()],
                    [round(v, 3) for v in self.input_scale.tolist()])

    def _input(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([observation, action], dim=-1)
        return (x - self.input_loc) / self.input_scale if self._standardize else x

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs) -> None:
        # State dicts written before input standardisation existed have no such buffers:
        # they were identity, which the defaults are.
        state_dict.setdefault(prefix + "input_loc", torch.zeros_like(self.input_loc))
        state_dict.setdefault(prefix + "input_scale", torch.ones_like(self.input_scale))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
        self._standardize = bool((self.input_loc != 0).any() or (self.input_scale != 1).any())

    # ------------------------------------------------------------------ compute
    def member_rewards(self, observation: torch.Tensor, action: torch.Tensor, *,
                       per_member: bool = False) -> torch.Tensor:
        """Per-member rewards, the raw ensemble output that the losses use (no mean).

        Args:
            observation: ``[*batch, obs_dim]``; with ``per_member``, ``[M, *batch, obs_dim]``.
            action: ``[*batch, action_dim]``; with ``per_member``, ``[M, *batch, action_dim]``.
            per_member: member ``m`` scores only ``observation[m]``, ``action[m]`` (each
                member trains on its own batch), in one batched kernel per layer.

        Returns:
            ``[*batch, M]``, members last (``batch`` without the member dim, with
            ``per_member``).
        """
        if not per_member:
            out = self.member_rewards_first(observation, action)
            return out.transpose(0, 1).reshape(*observation.shape[:-1], self.num_members)
        if observation.dim() < 2 or observation.shape[0] != self.num_members:
            raise ValueError(f"per_member=True reads inputs [members={self.num_members}, ...], "
                             f"got observation {tuple(observation.shape)}.")
        self._check_inputs(observation, action)
        x = self._input(observation, action).reshape(self.num_members, -1,
                                                     self.obs_dim + self.action_dim)
        out = self._batched_chain(x).squeeze(-1)  # [M, N]: layers take [M, N, in] as is
        return out.transpose(0, 1).reshape(*observation.shape[1:-1], self.num_members)

    def _check_inputs(self, observation: torch.Tensor, action: torch.Tensor) -> None:
        if observation.shape[:-1] != action.shape[:-1]:
            raise ValueError(
                f"observation {tuple(observation.shape)} and action {tuple(action.shape)} "
                "must share their batch dimensions.")
        if observation.shape[-1] != self.obs_dim or action.shape[-1] != self.action_dim:
            raise ValueError(
                f"expected observation [..., {self.obs_dim}] and action [..., "
                f"{self.action_dim}], got {tuple(observation.shape)} and "
                f"{tuple(action.shape)}.")

    def member_rewards_first(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Per-member rewards with members FIRST and the batch flattened: ``[M, N]``.

        The layout the kernels produce; reductions over members are cheapest in it (see
        :func:`ensemble_mean_std`).
        """
        self._check_inputs(observation, action)
        x = self._input(observation, action).reshape(-1, self.obs_dim + self.action_dim)
        # One row (an env step's label, once per collected step) runs faster on the batched
        # kernels (results/speed/env_step_label.md); the per-member GEMMs pay off over many rows.
        if (x.device.type == "cpu" and not torch.is_grad_enabled() and x.shape[0] > 1
                and self.cpu_inference_per_member):
            out = self._per_member_chain(x)
        else:
            out = self._batched_chain(x)
        return out.squeeze(-1)

    def _batched_chain(self, x: torch.Tensor) -> torch.Tensor:
        """All members at once, one kernel per layer: ``[N, in]`` (shared) or ``[M, N, in]``
        (one row per member) -> ``[M, N, 1]``."""
        hidden = _INPLACE_HIDDEN.get(self.activation, _ACTIVATIONS[self.activation])
        # Unpacked, not sliced: a ModuleList slice builds a new ModuleList on every call.
        *hidden_layers, last = self.layers
        for layer in hidden_layers:
            # In place: the layer output is a fresh tensor, and autograd supports in-place
            # leaky ReLU with a positive slope; it saves a full pass over memory per layer.
            x = hidden(layer(x))
        return _ACTIVATIONS[self._output_activation](last(x))

    def _per_member_chain(self, x: torch.Tensor) -> torch.Tensor:
        """One GEMM per member and layer over the whole chunk: ``[N, in]`` -> ``[M, N, 1]``.

        Used for CPU inference only (no autograd). On the CPU build of torch 2.13, batched
        GEMM (``baddbmm``) runs about 1.5x slower than separate GEMMs of the same shapes,
        single-threaded too (``results/speed/relabel.md`` measures both); the loop has ``M``
        iterations per layer, each over every row of the chunk, so it is not a per-row loop.
        GPUs and training keep :meth:`_batched_chain`.
        """
        hidden = _INPLACE_HIDDEN.get(self.activation, _ACTIVATIONS[self.activation])
        output = _ACTIVATIONS[self._output_activation]
        *hidden_layers, last = self.layers
        outs = []
        for member in range(self.num_members):
            h = x
            for layer in hidden_layers:
                h = hidden(layer.forward_member(h, member))
            outs.append(output(last.forward_member(h, member)))
        return torch.stack(outs)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        inputs = [tensordict.get(key, None) for key in self.in_keys]
        for key, value in zip(self.in_keys, inputs, strict=True):
            if value is None:
                raise KeyError(f"RewardEnsemble reads {key!r}, which the input lacks.")
        first = self.member_rewards_first(*inputs)  # [M, N]
        batch = inputs[0].shape[:-1]
        mean, std = ensemble_mean_std(first)
        values = (mean.reshape(*batch, 1), std.reshape(*batch, 1),
                  first.transpose(0, 1).reshape(*batch, self.num_members))
        # Not strict: fewer out_keys than outputs is allowed, the first ones are written.
        for key, value in zip(self.out_keys_source, values, strict=False):
            tensordict.set(key, value)
        return tensordict

    # ------------------------------------------------------------------ init / io
    def zero_init_(self) -> RewardEnsemble:
        """Sets every weight and bias to zero (the paper's zero-initialisation ablation)."""
        with torch.no_grad():
            for p in self.parameters():
                p.zero_()
        return self

    def _init_kwargs(self) -> dict[str, Any]:
        return {
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "num_members": self.num_members,
            "hidden_sizes": self.hidden_sizes,
            "activation": self.activation,
            "output_activation": self.activation_history[0][1],
            "in_keys": list(self.in_keys),
            "out_keys": list(self.out_keys_source),
        }

    def save(self, path: str | os.PathLike) -> None:
        """Writes weights, constructor arguments, output activation and history to ``path``.

        A saved model thus records which output activations it was trained with
        (:attr:`activation_history`), not only the current one.
        """
        torch.save({
            "format": _SAVE_FORMAT,
            "kwargs": self._init_kwargs(),
            "state_dict": self.state_dict(),
            "output_activation": self._output_activation,
            "activation_history": list(self.activation_history),
        }, path)

    @classmethod
    def load(cls, path: str | os.PathLike,
             map_location: str | torch.device | None = "cpu") -> RewardEnsemble:
        """Rebuilds a model written by :meth:`save`, history and current activation included.

        Args:
            path: the file.
            map_location: the device the model is rebuilt on (``"auto"`` allowed), whatever
                device it was saved from; None: torch's default device, the CPU unless set.
        """
        device = resolve_device(map_location)
        blob = torch.load(path, map_location=device, weights_only=True)
        if blob.get("format") != _SAVE_FORMAT:
            raise ValueError(f"{path} is not a RewardEnsemble file (format {blob.get('format')}).")
        model = cls(**blob["kwargs"], device=device)
        model.load_state_dict(blob["state_dict"])
        model._output_activation = blob["output_activation"]
        model.activation_history = [tuple(entry) for entry in blob["activation_history"]]
        return model

    def extra_repr(self) -> str:
        return (f"members={self.num_members}, hidden={list(self.hidden_sizes)}, "
                f"activation={self.activation}, output_activation={self._output_activation}"
                + (", inputs standardised" if self._standardize else ""))
