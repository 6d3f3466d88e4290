"""Learned-reward relabelling: a TorchRL transform, and an in-place rewrite of a buffer."""

from __future__ import annotations

import contextlib

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, ReplayBuffer, Unbounded
from torchrl.envs import Transform

from sdp_torchrl.rewards._model import RewardEnsemble, ensemble_mean_std
from sdp_torchrl.utils import module_device

LEARNED_REWARD = "learned_reward"
LEARNED_REWARD_STD = "learned_reward_std"


def _autocast(bf16: bool, device_type: str):
    return torch.autocast(device_type, dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()


@torch.no_grad()
def predict_reward(
    reward_model: RewardEnsemble,
    observation: torch.Tensor,
    action: torch.Tensor,
    *,
    bf16: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The ensemble-mean reward and the std across members, each ``[*batch, 1]`` float32.

    The model runs on its own device: inputs are moved there and the results come back on
    the inputs' device (a CPU env step labelled by a GPU model gets CPU rewards). Both are
    no-ops when the inputs are already on the model's device.
    """
    source = observation.device
    # The ensemble's own property: module_device walks the parameter generator, a fifth of
    # the label's cost on an env step.
    device = (reward_model.device if isinstance(reward_model, RewardEnsemble)
              else module_device(reward_model)) or source
    # On an env path the action may still be float64 (DoubleToFloat converts it back for
    # the simulator before later transforms' _step sees it); a no-op for float32 inputs.
    observation = observation.to(device=device, dtype=torch.float32)
    action = action.to(device=device, dtype=torch.float32)
    with _autocast(bf16, device.type):
        members = reward_model.member_rewards_first(observation, action).float()
    mean, std = ensemble_mean_std(members)
    batch = observation.shape[:-1]
    return mean.reshape(*batch, 1).to(source), std.reshape(*batch, 1).to(source)


class LearnedReward(Transform):
    """Writes r̂(s_t, a_t) at ``("next", out_key)``, beside the true ``("next", "reward")``.

    The learned reward of a transition lives under ``"next"`` like the true one, so SAC reads
    it through ``SACLoss.set_keys(reward="learned_reward")`` and the true reward stays for
    evaluation and scripted teachers. The ensemble std goes to ``("next", std_key)`` for
    RUNE's exploration bonus.

    - On an env, it labels each step as it happens: the action is needed, so it acts in
      ``_step``, which sees the root (s_t, a_t) and the next tensordict. With
      ``per_step=False`` it writes zeros there instead, and the collector labels each
      collected batch in one call (``postproc=transform``, i.e. :meth:`forward`): the same
      labels whenever the model does not change within a batch, at a fraction of the cost
      (one ensemble call was 35-44% of a labelled env step, ``results/speed/env_step_label.md``).
    - On a replay buffer (``TensorDictReplayBuffer(transform=LearnedReward(model))``), it
      labels every sampled batch with the current model (``forward``), so no relabelling
      pass is ever needed; :func:`relabel_buffer_` is the eager alternative.

    The model stays on its own device: moving the transform (or the env holding it, as a
    collector's ``env_device`` does) leaves the model where its owner put it, and inputs go
    to the model instead (:func:`predict_reward`). A CPU env can thus be labelled by a GPU
    model that the trainer keeps training on the GPU.

    Args:
        reward_model: the reward ensemble; its ``in_keys`` name the observation and action.
        out_key: the entry under ``"next"`` for the ensemble-mean reward.
        std_key: the entry under ``"next"`` for the ensemble std (None: not written).
        bf16: run the model under bfloat16 autocast (CPU inference speed-up).
        per_step: label in the env's ``_step`` (True); False leaves the labels to
            :meth:`forward` on each collected batch, and the env's steps carry zeros until
            then.

    Examples:
        >>> from sdp_torchrl import make_env
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> env = make_env("dmc:pendulum-swingup")
        >>> model = RewardEnsemble(3, 1)
        >>> env.append_transform(LearnedReward(model))  # doctest: +ELLIPSIS
        TransformedEnv(...)
        >>> env.rollout(4)["next", "learned_reward"].shape
        torch.Size([4, 1])
    """

    def __init__(
        self,
        reward_model: RewardEnsemble,
        *,
        out_key: str = LEARNED_REWARD,
        std_key: str | None = LEARNED_REWARD_STD,
        bf16: bool = False,
        per_step: bool = True,
    ) -> None:
        in_keys = list(reward_model.in_keys)
        # Env-level names: on an env, the next tensordict is what _step writes into.
        out_keys = [out_key] + ([std_key] if std_key else [])
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.reward_model = reward_model
        self.out_key, self.std_key, self.bf16 = out_key, std_key, bf16
        self.per_step = per_step

    def _apply(self, fn, recurse: bool = True):
        # Transform.to / TransformedEnv.to move every submodule; a Collector calls
        # env.to(env_device) even when the env is already there. Detach the model for the
        # move, so it stays on its owner's device (and its optimiser's parameters with it).
        model = self._modules.pop("reward_model")
        try:
            return super()._apply(fn, recurse)
        finally:
            self._modules["reward_model"] = model

    def _label(self, source: TensorDictBase, dest: TensorDictBase) -> None:
        mean, std = predict_reward(self.reward_model, *(source.get(k) for k in self.in_keys),
                                   bf16=self.bf16)
        dest.set(self.out_key, mean)
        if self.std_key:
            dest.set(self.std_key, std)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.per_step:
            self._label(tensordict, next_tensordict)
        else:
            self._zeros(next_tensordict)  # the batch's labels come from forward()
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        # No transition yet at reset; write zeros so the entry exists in every step's data,
        # as RewardSum does for the episode return.
        self._zeros(tensordict_reset)
        return tensordict_reset

    def _zeros(self, dest: TensorDictBase) -> None:
        zero = torch.zeros(*dest.batch_size, 1)
        dest.set(self.out_key, zero)
        if self.std_key:
            dest.set(self.std_key, zero.clone())

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._label(tensordict, tensordict.get("next"))
        return tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        shape = (*observation_spec.shape, 1)
        observation_spec[self.out_key] = Unbounded(shape=shape, dtype=torch.float32)
        if self.std_key:
            observation_spec[self.std_key] = Unbounded(shape=shape, dtype=torch.float32)
        return observation_spec


def _storage_td(buffer: ReplayBuffer) -> TensorDictBase:
    storage = buffer.storage
    data = getattr(storage, "_storage", None)
    if not isinstance(data, TensorDictBase):
        raise TypeError(
            "relabel_buffer_ needs a TensorDict-backed storage (LazyTensorStorage or "
            f"LazyMemmapStorage); got {type(storage).__name__}.")
    return data


@torch.no_grad()
def relabel_buffer_(
    buffer: ReplayBuffer,
    reward_model: RewardEnsemble,
    *,
    chunk_size: int = 4_096,
    out_key: str = LEARNED_REWARD,
    std_key: str | None = LEARNED_REWARD_STD,
    freeze_prior: bool = False,
    prior_key: str = "is_prior",
    prior_value: float | None = None,
    bf16: bool = False,
) -> int:
    """Rewrites the learned reward (and its std) of every stored transition in place.

    PEBBLE relabels the whole buffer after every reward update, because the reward model is
    non-stationary. The prior (sub-optimal) data is relabelled too, per the paper's
    relabelling appendix; ``freeze_prior=True`` keeps it at its pseudo-label instead, for
    that ablation (the reference code's "skip prior data" branch was a no-op; this one is
    tested). Work is done on the raw storage in chunks of ``chunk_size`` rows, one
    vectorised ensemble call per chunk, so no transform runs and nothing is copied per item.

    The chunks run on the model's device. With the storage on the same device (the trainer
    builds both on its device) nothing is copied; a storage elsewhere (e.g. memory-mapped
    on the CPU with a GPU model) has each chunk sent to the model and its rewards written
    back.

    Args:
        buffer: a replay buffer whose storage holds ``observation``, ``action`` and
            ``("next", out_key)``.
        reward_model: the current reward ensemble.
        chunk_size: rows per model call. 4096 keeps a chunk's [M, chunk, 128] activations
            in cache; on the 2-core dev machine it ran 1.7x faster than 65536 (see
            ``results/speed/relabel.md``).
        out_key: learned-reward entry under ``"next"``.
        std_key: ensemble-std entry under ``"next"`` (None: not written).
        freeze_prior: leave rows with ``prior_key`` set untouched.
        prior_key: the marker column of prior rows.
        prior_value: with ``freeze_prior``, the value the prior rows keep (their r_min
            pseudo-label); None keeps whatever they hold, and their std is set to 0.
        bf16: bfloat16 autocast for the model (about 3x faster on AVX-512 BF16 CPUs; the
            error against float32 is measured in ``benchmarks/relabel.py``).

    Returns:
        The number of rows rewritten.
    """
    data = _storage_td(buffer)
    n = len(buffer.storage)
    obs_key, act_key = reward_model.in_keys
    nxt = data.get("next")
    reward = nxt.get(out_key)
    std = nxt.get(std_key) if std_key and std_key in nxt.keys() else None
    if freeze_prior and prior_key not in data.keys():
        raise KeyError(f"freeze_prior=True needs the marker column {prior_key!r} in the buffer.")
    rewritten, frozen = 0, 0  # frozen: a device count, read once (no sync per chunk)
    for start in range(0, n, chunk_size):
        stop = min(start + chunk_size, n)
        mean, dev = predict_reward(reward_model, data.get(obs_key)[start:stop],
                                   data.get(act_key)[start:stop], bf16=bf16)
        if freeze_prior:
            prior = data.get(prior_key)[start:stop].reshape(mean.shape).bool()
            keep = reward[start:stop] if prior_value is None else torch.full_like(mean, prior_value)
            mean = torch.where(prior, keep, mean)
            dev = torch.where(prior, torch.zeros_like(dev), dev)
            frozen = frozen + prior.sum()
        rewritten += stop - start
        reward[start:stop] = mean
        if std is not None:
            std[start:stop] = dev
    return rewritten - int(frozen)
