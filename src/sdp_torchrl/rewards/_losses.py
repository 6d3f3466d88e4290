"""Reward-model losses: Bradley-Terry preferences, scalar ratings, and SDP pre-training.

Each loss holds the reward model as its only submodule, so its ``loss_*`` entries carry
gradients into the reward model and nowhere else. The reward model is anything with
``member_rewards(observation, action) -> [*batch, M]`` (e.g. :class:`RewardEnsemble`);
every loss is the mean over the ``M`` members of each member's own loss.

By default all members score the same queries. With ``member_batches=True`` the input's
leading batch dimension is the ensemble's: member ``m`` scores only row ``m``, so each member
trains on its own batch, as the PEBBLE reference does (one permutation of the labels per
member). That needs ``member_rewards(..., per_member=True)``, which
:class:`RewardEnsemble` has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import nn
from torchrl.objectives import LossModule


def _join(prefix: NestedKey, key: NestedKey) -> tuple[str, ...]:
    """``("segment_0", "observation")`` from a sub-tensordict key and a leaf key."""
    prefix = (prefix,) if isinstance(prefix, str) else tuple(prefix)
    key = (key,) if isinstance(key, str) else tuple(key)
    return (*prefix, *key)


def _require(td: TensorDictBase, key: NestedKey) -> torch.Tensor:
    # tensordict 0.15's get returns None for a missing key; fail with the key's name instead.
    value = td.get(key, None)
    if value is None:
        raise KeyError(f"{key!r} is missing from the input; its keys are "
                       f"{sorted(map(str, td.keys(True, True)))} (rename with set_keys).")
    return value


def _per_item(value: torch.Tensor, batch: torch.Size, name: str) -> torch.Tensor:
    """Accepts ``[*batch]`` or TorchRL's ``[*batch, 1]`` and returns ``[*batch]``."""
    if value.shape == (*batch, 1):
        value = value.squeeze(-1)
    if value.shape != batch:
        raise ValueError(f"{name} must have shape {tuple(batch)} (or with a trailing 1), "
                         f"got {tuple(value.shape)}.")
    return value


def _read_mask(td: TensorDictBase, key: NestedKey, batch: torch.Size) -> torch.Tensor | None:
    mask = td.get(key, None)
    if mask is None:
        return None
    return _per_item(mask, batch, f"mask {key!r}").to(torch.bool)


def _member_mean(value: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean over members (last dim) of each member's mean over its kept items.

    ``value`` is ``[*items, M]``; ``mask`` is ``[*items, M]`` or ``[*items, 1]`` (shared by
    the members). A member with no kept item contributes 0, with a defined, zero gradient.
    """
    if mask is None:
        return value.mean()
    items = tuple(range(value.dim() - 1))
    # where, not multiply: a masked item may hold inf/nan, and nan * 0 is nan.
    kept = torch.where(mask, value, torch.zeros_like(value))
    return (kept.sum(items) / mask.expand_as(value).sum(items).clamp_min(1)).mean()


def _masked_mean(value: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean of ``value`` over the kept items; 0 (with a defined, zero gradient) if none kept."""
    if mask is None:
        return value.mean()
    # where, not multiply: a masked item may hold inf/nan, and nan * 0 is nan.
    kept = torch.where(mask, value, torch.zeros_like(value))
    return kept.sum() / mask.sum().clamp_min(1)


class _RewardLoss(LossModule):
    """Shared plumbing: the reward model, its obs/action keys, ``in_keys``/``out_keys``."""

    _metric_keys: tuple[str, ...] = ()

    def __init__(self, reward_model: nn.Module, *, member_batches: bool = False) -> None:
        super().__init__()
        if not callable(getattr(reward_model, "member_rewards", None)):
            raise TypeError("reward_model must define member_rewards(observation, action) "
                            "-> [*batch, M], as RewardEnsemble does.")
        if member_batches and getattr(reward_model, "num_members", None) is None:
            raise TypeError("member_batches=True needs a reward model with num_members and "
                            "member_rewards(..., per_member=True), as RewardEnsemble has.")
        self.reward_model = reward_model
        self.member_batches = member_batches
        # Follow the reward model's own keys, so a model built with in_keys=["obs", "act"]
        # needs no matching set_keys call on its losses.
        model_keys = getattr(reward_model, "in_keys", None)
        if model_keys is not None and len(model_keys) == 2:
            self.tensor_keys.observation, self.tensor_keys.action = model_keys
        self._set_in_keys()

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        # No value estimator here; only the loss's own in_keys follow renamed keys.
        self._set_in_keys()

    def _set_in_keys(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def in_keys(self) -> list[NestedKey]:
        return self._in_keys

    @in_keys.setter
    def in_keys(self, values: list[NestedKey]) -> None:
        self._in_keys = list(values)

    @property
    def out_keys(self) -> list[str]:
        return ["loss_reward", *self._metric_keys]

    def _rewards(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Per-member rewards ``[*items, M]``: on shared inputs ``[*items, ...]``, or with
        ``member_batches`` on inputs ``[M, *items, ...]``, member ``m`` on row ``m``."""
        if self.member_batches:
            return self.reward_model.member_rewards(observation, action, per_member=True)
        return self.reward_model.member_rewards(observation, action)

    def _by_member(self, value: torch.Tensor) -> torch.Tensor:
        """A per-query value ``[*batch]`` laid out as the rewards: ``[*items, M]`` with
        ``member_batches`` (the leading dim moved last), else ``[*items, 1]``, shared."""
        return value.movedim(0, -1) if self.member_batches else value.unsqueeze(-1)

    def _check_batch(self, batch: torch.Size) -> None:
        members = getattr(self.reward_model, "num_members", None)
        if self.member_batches and (len(batch) < 2 or batch[0] != members):
            raise ValueError(
                f"member_batches=True reads a batch [members={members}, queries, ...], one "
                f"row of queries per member; got batch {tuple(batch)}. Index the labels "
                "with one permutation per member (fit_reward_model does), or build the loss "
                "with member_batches=False to score the same queries with every member.")

    def _members(self, td: TensorDictBase, prefix: NestedKey | None = None) -> torch.Tensor:
        keys = self.tensor_keys
        if prefix is None:
            return self._rewards(_require(td, keys.observation), _require(td, keys.action))
        return self._rewards(_require(td, _join(prefix, keys.observation)),
                             _require(td, _join(prefix, keys.action)))


class BradleyTerryLoss(_RewardLoss):
    """Cross-entropy of Bradley-Terry preference predictions, with soft labels.

    Implements the paper's equations 1-2 (PEBBLE's reward loss). For each member,
    ``P(σ¹ ≻ σ⁰) = softmax([Σ_t r̂(σ⁰_t), Σ_t r̂(σ¹_t)])[1]``, and the loss is the
    cross-entropy against the target distribution ``[1 - y, y]``. Labels stay floats: a tie
    (``y = 0.5``) pulls the two segment returns together instead of being cast to a class.
    ``loss_reward`` is the mean over members of each member's mean cross-entropy.

    Input: a tensordict of batch ``[B]`` with sub-tensordicts ``segment_0`` and
    ``segment_1`` of batch ``[B, T]`` (each holding ``observation`` and ``action``), a float
    ``label`` ``[B]`` (or ``[B, 1]``) in ``[0, 1]`` where 1 means segment_1 is preferred,
    and optionally a bool ``mask`` ``[B]``: ``False`` drops a query (e.g. one the teacher
    skipped). With every query masked the loss is 0 and its gradient is zero. With
    ``member_batches=True`` every ``[B]`` above is ``[M, B]``: row ``m`` is member ``m``'s.

    Logged (detached): ``accuracy``, the share of decisive (``y != 0.5``) kept (member,
    query) pairs whose preferred segment the member ranks higher (a member with equal
    returns predicts segment_0): with shared queries, the mean over members of each
    member's share; NaN when no decisive query is kept, as there is nothing to score.
    ``logit_gap``: mean ``|Σ r̂(σ¹) - Σ r̂(σ⁰)|`` over kept (member, query) pairs.
    ``num_queries``: kept queries per member (with ``member_batches``, the floor of the mean
    over members).

    Args:
        reward_model: a module with ``member_rewards(observation, action) -> [*batch, M]``,
            e.g. :class:`~sdp_torchrl.rewards.RewardEnsemble`.
        member_batches: the input holds one batch of queries per member (see the module
            docstring); ``accuracy`` and ``logit_gap`` then pool over members' queries and
            ``num_queries`` is per member.

    Keys (``set_keys``): ``segment_0``, ``segment_1``, ``label``, ``mask``, and the leaf
    keys ``observation``, ``action`` read inside each segment (default: the reward model's
    ``in_keys``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.rewards import BradleyTerryLoss, RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(16,))
        >>> seg = lambda: TensorDict(observation=torch.randn(8, 5, 3),
        ...                          action=torch.randn(8, 5, 1), batch_size=[8, 5])
        >>> td = TensorDict(segment_0=seg(), segment_1=seg(),
        ...                 label=torch.tensor([0., 1., .5, 1., 0., 0., 1., .5]), batch_size=[8])
        >>> out = BradleyTerryLoss(model)(td)
        >>> out["loss_reward"].backward()
        >>> sorted(out.keys())
        ['accuracy', 'logit_gap', 'loss_reward', 'num_queries']
    """

    _metric_keys = ("accuracy", "logit_gap", "num_queries")

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys of :class:`BradleyTerryLoss`.

        Attributes:
            segment_0: sub-tensordict of the first segment, batch ``[B, T]``.
            segment_1: sub-tensordict of the second segment, batch ``[B, T]``.
            label: float preference in ``[0, 1]``, 1 = segment_1 preferred.
            mask: optional bool, ``False`` drops a query.
            observation: observation key inside each segment.
            action: action key inside each segment.
        """

        segment_0: NestedKey = "segment_0"
        segment_1: NestedKey = "segment_1"
        label: NestedKey = "label"
        mask: NestedKey = "mask"
        observation: NestedKey = "observation"
        action: NestedKey = "action"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def _set_in_keys(self) -> None:
        k = self.tensor_keys
        self._in_keys = [_join(seg, leaf) for seg in (k.segment_0, k.segment_1)
                         for leaf in (k.observation, k.action)] + [k.label, k.mask]

    def _segment_returns(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-member returns ``[*B, M]`` of both segments, from one reward-model call
        (``[*B]`` are the queries of one member with ``member_batches``)."""
        k = self.tensor_keys
        obs0 = _require(td, _join(k.segment_0, k.observation))
        obs1 = _require(td, _join(k.segment_1, k.observation))
        act0 = _require(td, _join(k.segment_0, k.action))
        act1 = _require(td, _join(k.segment_1, k.action))
        if obs0.shape == obs1.shape and act0.shape == act1.shape:
            # The pair dim goes after the member dim when each member has its own rows.
            dim = 1 if self.member_batches else 0
            members = self._rewards(torch.stack([obs0, obs1], dim), torch.stack([act0, act1], dim))
            ret = members.sum(-2)  # time is the segments' last batch dim
            return ret[0], ret[1]
        # Segments of different lengths: still valid for Bradley-Terry, two calls.
        return self._rewards(obs0, act0).sum(-2), self._rewards(obs1, act1).sum(-2)

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = self.tensor_keys
        batch = tensordict.batch_size
        self._check_batch(batch)
        label = _per_item(_require(tensordict, keys.label), batch, f"label {keys.label!r}")
        if not torch.is_floating_point(label):
            label = label.float()  # soft targets: never the other way round
        if ((label < 0) | (label > 1)).any():
            raise ValueError(f"labels must lie in [0, 1] (1 = segment_1 preferred, 0.5 = tie), "
                             f"got values in [{label.min().item():g}, {label.max().item():g}].")
        mask = _read_mask(tensordict, keys.mask, batch)

        # Segment returns per member, [*B, M] each; labels and mask as [*B, M] or [*B, 1].
        ret0, ret1 = self._segment_returns(tensordict)
        label = self._by_member(label)
        mask = None if mask is None else self._by_member(mask)
        log_p = torch.log_softmax(torch.stack([ret0, ret1], dim=-1), dim=-1)  # [*B, M, 2]
        target = torch.stack([1.0 - label, label], dim=-1).to(log_p.dtype)
        ce = -(target * log_p).sum(-1)  # [*B, M]
        loss = _member_mean(ce, mask)

        with torch.no_grad():
            kept = (torch.ones_like(label, dtype=torch.bool) if mask is None else mask
                    ).expand_as(ce)
            decisive = kept & (label != 0.5)
            correct = ((ret1 > ret0) == (label > 0.5)).float()  # [*B, M]
            n_decisive = decisive.sum()
            accuracy = torch.where(
                n_decisive > 0,
                (correct * decisive).sum() / n_decisive.clamp_min(1),
                torch.full((), math.nan, device=label.device))
            gap = _masked_mean((ret1 - ret0).abs(), kept)
        return TensorDict(
            loss_reward=loss,
            accuracy=accuracy,
            logit_gap=gap,
            num_queries=kept.sum() // ce.shape[-1],  # per member
            batch_size=[],
        )


class RatingMSELoss(_RewardLoss):
    """Squared error between a segment's predicted return and its scalar rating.

    Implements the paper's equation 3 for scalar feedback (R-PEBBLE, Deep TAMER): for each
    member, ``(y - Σ_t r̂(σ_t))²``; ``loss_reward`` is the mean over members of each
    member's mean squared error.

    Input: a tensordict of batch ``[B]`` with a sub-tensordict ``segment`` of batch
    ``[B, T]`` (``observation``, ``action``), a float ``rating`` ``[B]`` (or ``[B, 1]``),
    and optionally a bool ``mask`` ``[B]`` (``False`` drops a segment). With
    ``member_batches=True`` every ``[B]`` above is ``[M, B]``: row ``m`` is member ``m``'s.

    Logged (detached): ``pred_mean``, the mean predicted segment return over members and
    kept segments; ``num_queries`` (per member).

    Args:
        reward_model: a module with ``member_rewards(observation, action) -> [*batch, M]``.
        member_batches: the input holds one batch of segments per member (see the module
            docstring).

    Keys (``set_keys``): ``segment``, ``rating``, ``mask``, ``observation``, ``action``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.rewards import RatingMSELoss, RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(16,))
        >>> seg = TensorDict(observation=torch.randn(4, 5, 3), action=torch.randn(4, 5, 1),
        ...                  batch_size=[4, 5])
        >>> td = TensorDict(segment=seg, rating=torch.rand(4), batch_size=[4])
        >>> RatingMSELoss(model)(td)["loss_reward"].shape
        torch.Size([])
    """

    _metric_keys = ("pred_mean", "num_queries")

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys of :class:`RatingMSELoss`.

        Attributes:
            segment: sub-tensordict of the rated segment, batch ``[B, T]``.
            rating: the teacher's float rating.
            mask: optional bool, ``False`` drops a segment.
            observation: observation key inside the segment.
            action: action key inside the segment.
        """

        segment: NestedKey = "segment"
        rating: NestedKey = "rating"
        mask: NestedKey = "mask"
        observation: NestedKey = "observation"
        action: NestedKey = "action"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def _set_in_keys(self) -> None:
        k = self.tensor_keys
        self._in_keys = [_join(k.segment, k.observation), _join(k.segment, k.action),
                         k.rating, k.mask]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = self.tensor_keys
        batch = tensordict.batch_size
        self._check_batch(batch)
        rating = _per_item(_require(tensordict, keys.rating), batch, f"rating {keys.rating!r}")
        mask = _read_mask(tensordict, keys.mask, batch)
        pred = self._members(tensordict, keys.segment).sum(-2)  # [*B, M]
        rating = self._by_member(rating).to(pred.dtype)
        mask = None if mask is None else self._by_member(mask)
        loss = _member_mean((pred - rating).pow(2), mask)
        with torch.no_grad():
            kept = (torch.ones_like(rating, dtype=torch.bool) if mask is None else mask
                    ).expand_as(pred)
            pred_mean = _masked_mean(pred, kept)
        return TensorDict(loss_reward=loss, pred_mean=pred_mean,
                          num_queries=kept.sum() // pred.shape[-1], batch_size=[])


class PretrainMSELoss(_RewardLoss):
    """SDP phase 1: regress the reward model onto the pseudo-label ``r_min``.

    The paper's Algorithm 1 pseudo-labels the sub-optimal data as
    ``D_sub = {s_i, a_i, r_min}`` and optimises ``r̂`` on it "with L^MSE (equation 3)".
    Equation 3 is written for segments, so the paper admits two readings:

    - ``form="per_transition"`` (the default, and an interpretation): each transition is a
      segment of length 1, so the loss is the mean over members and transitions of
      ``(r̂(s, a) - r_min)²``. Input: any batch shape, e.g. ``[N]`` transitions.
    - ``form="segment_sum"``: equation 3 taken literally, as the authors' code does: input
      batch ``[*B, T]`` (segments along the last batch dim), target ``T * r_min``, loss
      ``(Σ_t r̂(s_t, a_t) - T * r_min)²``. Only the segment sum is pinned, not each step.

    If the tensordict holds the ``reward`` key, it is used as the (pseudo-)label instead of
    the constant ``r_min`` (summed over time in ``segment_sum``). By default that key is the
    root ``"reward"``, not TorchRL's ``("next", "reward")`` where the TRUE reward lives, so
    true rewards are never read unless asked for with ``set_keys``. An optional bool
    ``mask`` (batch-shaped for ``per_transition``, ``[*B]`` for ``segment_sum``) drops items.

    Every forward checks ``reward_model.check_r_min(r_min)`` when the model has it, so a
    tanh output with ``r_min = -1`` (an asymptote) fails instead of training forever.

    Logged (detached): ``pred_mean``, the mean predicted per-step reward over members and
    kept items.

    Args:
        reward_model: a module with ``member_rewards(observation, action) -> [*batch, M]``.
        r_min: the pseudo-label, the task's minimum per-step reward (0 in the paper's tasks).
        form: ``"per_transition"`` or ``"segment_sum"``, see above.

    Keys (``set_keys``): ``observation``, ``action``, ``reward``, ``mask``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.rewards import PretrainMSELoss, RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(16,))
        >>> td = TensorDict(observation=torch.randn(32, 3), action=torch.randn(32, 1),
        ...                 batch_size=[32])
        >>> out = PretrainMSELoss(model, r_min=0.0)(td)
        >>> sorted(out.keys())
        ['loss_reward', 'pred_mean']
    """

    _metric_keys = ("pred_mean",)

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys of :class:`PretrainMSELoss`.

        Attributes:
            observation: observation key.
            action: action key.
            reward: optional per-transition pseudo-label; absent means ``r_min``.
            mask: optional bool, ``False`` drops an item.
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        reward: NestedKey = "reward"
        mask: NestedKey = "mask"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def __init__(
        self,
        reward_model: nn.Module,
        r_min: float,
        form: Literal["per_transition", "segment_sum"] = "per_transition",
    ) -> None:
        if form not in ("per_transition", "segment_sum"):
            raise ValueError(f"form must be 'per_transition' or 'segment_sum', got {form!r}.")
        super().__init__(reward_model)
        self.r_min = float(r_min)
        self.form = form

    def _set_in_keys(self) -> None:
        k = self.tensor_keys
        self._in_keys = [k.observation, k.action, k.reward, k.mask]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        # Checked per call, not at construction: the activation is swapped between phases.
        check = getattr(self.reward_model, "check_r_min", None)
        if callable(check):
            check(self.r_min)
        keys = self.tensor_keys
        batch = tensordict.batch_size
        pred = self._members(tensordict)  # [*batch, M]
        label = tensordict.get(keys.reward, None)
        if label is not None:
            label = _per_item(label, batch, f"reward {keys.reward!r}").to(pred.dtype)

        if self.form == "per_transition":
            target = label if label is not None else torch.full_like(pred[..., 0], self.r_min)
            mask = _read_mask(tensordict, keys.mask, batch)
            steps = 1
        else:
            if len(batch) < 1:
                raise ValueError("form='segment_sum' needs a batch [*B, T] with a time dim.")
            steps = batch[-1]
            pred = pred.sum(-2)  # [*B, M]
            target = (label.sum(-1) if label is not None
                      else torch.full_like(pred[..., 0], steps * self.r_min))
            mask = _read_mask(tensordict, keys.mask, batch[:-1])
        se = (pred - target.unsqueeze(-1)).pow(2)
        loss = _masked_mean(se.mean(-1), mask)
        with torch.no_grad():
            pred_mean = _masked_mean(pred.mean(-1), mask) / steps
        return TensorDict(loss_reward=loss, pred_mean=pred_mean, batch_size=[])
