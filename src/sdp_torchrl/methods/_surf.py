"""SURF (Park et al., 2022): semi-supervised reward learning with temporal cropping on PEBBLE.

Two additions to PEBBLE's reward loss, nothing else changes:

- every feedback session also keeps ``μ`` times as many *unlabeled* pairs from the query
  pool; the reward model trains on those whose prediction is confident, with its own hard
  prediction as the label (FixMatch-style pseudo-labelling);
- labelled and unlabeled pairs are cropped in time to a random length before the loss, so
  the model sees many shifted views of each stored (longer) segment.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import nn

from sdp_torchrl.loop import HumanInTheLoopTrainer
from sdp_torchrl.rewards import BradleyTerryLoss
from sdp_torchrl.utils import override_fields


@dataclass(frozen=True)
class SURFConfig:
    """SURF's values (``tab:baseline_hyperparameters``).

    The paper's table names the confidence threshold λ; here it is ``confidence`` (τ in
    the SURF paper). Segments are collected at length 60 (the trainer's
    ``QueryConfig.segment_length``, set by the run's preset) and cropped to
    ``[crop_min, crop_max]`` steps.

    Attributes:
        confidence: τ, the least ``max(P, 1 - P)`` for an unlabeled pair to be used.
        unlabeled_ratio: μ, unlabeled pairs kept per label, and drawn per labelled pair in
            each reward-model step.
        loss_weight: the weight of the unlabeled cross-entropy.
        crop_min: shortest crop (steps).
        crop_max: longest crop (steps); segments must be at least this long.
    """

    confidence: float = 0.99
    unlabeled_ratio: int = 4
    loss_weight: float = 1.0
    crop_min: int = 45
    crop_max: int = 55

    def __post_init__(self) -> None:
        if not 0.5 <= self.confidence <= 1.0:
            raise ValueError(f"confidence must lie in [0.5, 1], got {self.confidence}.")
        if self.unlabeled_ratio < 0:
            raise ValueError(f"unlabeled_ratio must be >= 0, got {self.unlabeled_ratio}.")
        if not 1 <= self.crop_min <= self.crop_max:
            raise ValueError(f"need 1 <= crop_min <= crop_max, got {self.crop_min}, "
                             f"{self.crop_max}.")

    def override(self, **changes: Any) -> SURFConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "SURF config", changes)


def check_segment_length(segment_length: int, cfg: SURFConfig) -> None:
    """Raises a ValueError if segments of ``segment_length`` steps cannot be cropped to
    ``cfg.crop_max``.

    Args:
        segment_length: steps per stored segment.
        cfg: SURF's values.
    """
    if segment_length < cfg.crop_max:
        raise ValueError(
            f"SURF crops segments to at most {cfg.crop_max} steps, but they are "
            f"{segment_length} long; collect longer segments (the paper: 60) or lower crop_max.")


def sample_crop_length(cfg: SURFConfig, generator: torch.Generator | None = None) -> int:
    """One crop length ``L`` uniform in ``[cfg.crop_min, cfg.crop_max]``.

    Args:
        cfg: SURF's values.
        generator: the random source.
    """
    return int(torch.randint(cfg.crop_min, cfg.crop_max + 1, (), generator=generator))


def _gather_time(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``x[i, index[i, j], ...]`` for ``x`` ``[B, T, ...]`` and ``index`` ``[B, L]``."""
    b, length = index.shape
    idx = index.to(x.device).reshape(b, length, *([1] * (x.dim() - 2)))
    return torch.gather(x, 1, idx.expand(b, length, *x.shape[2:]))


def temporal_crop(
    pairs: TensorDictBase,
    length: int,
    generator: torch.Generator | None = None,
    *,
    segment_keys: Sequence[NestedKey] = ("segment_0", "segment_1"),
) -> TensorDictBase:
    """Crops each segment of each pair to a window of ``length`` consecutive steps.

    Every segment of every pair gets its own start, uniform in ``[0, T - length]``: the two
    segments of a pair are shifted independently, as in SURF. Windows are gathered with
    index arithmetic, all pairs at once. Every leaf of a segment (observation, action, and
    whatever else it holds) is cropped alike; the other entries of ``pairs`` are kept.

    Args:
        pairs: batch ``[B]`` with sub-tensordicts ``segment_keys`` of batch ``[B, T]``.
        length: the window length ``L``, at most ``T``.
        generator: the random source of the starts.
        segment_keys: the segments to crop.

    Returns:
        A new tensordict whose segments have batch ``[B, length]``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> t = torch.arange(60.).expand(4, 60).unsqueeze(-1)
        >>> seg = lambda: TensorDict(observation=t, batch_size=[4, 60])
        >>> pairs = TensorDict(segment_0=seg(), segment_1=seg(), batch_size=[4])
        >>> temporal_crop(pairs, 50)["segment_0", "observation"].shape
        torch.Size([4, 50, 1])
    """
    out = pairs.copy()
    for key in segment_keys:
        segment = pairs.get(key)
        b, t = segment.batch_size[:2]
        if not 1 <= length <= t:
            raise ValueError(f"cannot crop segments of {t} steps to {length}.")
        start = torch.randint(0, t - length + 1, (b,), generator=generator)
        index = start.unsqueeze(1) + torch.arange(length)  # [B, L]

        out.set(key, segment.apply(lambda x, index=index: _gather_time(x, index),
                                   batch_size=[b, length]))
    return out


def pseudo_label_loss(
    ret0: torch.Tensor, ret1: torch.Tensor, confidence: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """SURF's unlabeled cross-entropy, judged per ensemble member.

    For member ``m`` and pair ``i``, ``P = softmax([ret0, ret1])[1]``; the pair is confident
    when ``max(P, 1 - P) >= confidence``, and its pseudo-label (no gradient) is 1 if
    ``P > 0.5`` else 0. The loss is the mean over members of ``Σ_i mask · CE / N``: as in
    FixMatch, the denominator counts every unlabeled pair, confident or not, so a model that
    is rarely confident gets a small unlabeled loss.

    Args:
        ret0: per-member returns of segment_0, ``[N, M]``.
        ret1: per-member returns of segment_1, ``[N, M]``.
        confidence: the threshold τ.

    Returns:
        The loss (a scalar) and the confidence mask ``[N, M]``.
    """
    log_p = torch.log_softmax(torch.stack([ret0, ret1], dim=-1), dim=-1)  # [N, M, 2]
    with torch.no_grad():
        p1 = log_p[..., 1].exp()
        mask = torch.maximum(p1, 1.0 - p1) >= confidence
        pseudo = (p1 > 0.5).long()
    ce = -log_p.gather(-1, pseudo.unsqueeze(-1)).squeeze(-1)  # [N, M]
    # where, not multiply: a saturated, unconfident pair may hold an inf cross-entropy.
    loss = torch.where(mask, ce, torch.zeros_like(ce)).mean(0).mean()
    return loss, mask


class SURFLoss(BradleyTerryLoss):
    """Bradley-Terry on cropped labelled pairs plus pseudo-labelled cropped unlabeled pairs.

    Implements SURF's reward loss (Park et al., 2022) on top of :class:`BradleyTerryLoss`:

    ``loss_labeled``: the Bradley-Terry cross-entropy of the labelled batch after
    :func:`temporal_crop` (soft labels, so ties still pull toward 0.5).
    ``loss_unlabeled``: ``loss_weight`` × :func:`pseudo_label_loss` on
    ``unlabeled_ratio · B`` pairs drawn from :attr:`unlabeled` (without replacement when it
    holds enough, with replacement otherwise), cropped too. Confidence and pseudo-labels are
    per member, as SURF's reference trains each member on its own predictions. One crop
    length per call serves the labelled and the unlabeled pairs. With no unlabeled pairs
    stored (or ``unlabeled_ratio = 0``) ``loss_unlabeled`` is 0.

    Logged (detached): ``accuracy``, ``logit_gap``, ``num_queries`` (labelled, cropped, as
    in :class:`BradleyTerryLoss`); ``confident_fraction``, the share of (unlabeled pair,
    member) with confidence ≥ τ (NaN without unlabeled pairs); ``num_unlabeled``;
    ``crop_length``.

    Args:
        reward_model: a module with ``member_rewards(observation, action) -> [*batch, M]``.
        cfg: SURF's values.
        unlabeled: the unlabeled pairs, batch ``[N]`` with ``segment_0``/``segment_1`` of
            batch ``[N, T]``; replace it as the set grows.
        generator: the random source of the crops and the unlabeled draws.

    Keys (``set_keys``): those of :class:`BradleyTerryLoss`; the unlabeled pairs use the same
    segment and leaf keys.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(16,))
        >>> seg = lambda n: TensorDict(observation=torch.randn(n, 60, 3),
        ...                            action=torch.randn(n, 60, 1), batch_size=[n, 60])
        >>> pairs = lambda n: TensorDict(segment_0=seg(n), segment_1=seg(n), batch_size=[n])
        >>> loss = SURFLoss(model, SURFConfig(), unlabeled=pairs(32))
        >>> td = pairs(8)
        >>> td["label"] = torch.tensor([0., 1., .5, 1., 0., 0., 1., .5])
        >>> out = loss(td)
        >>> (out["loss_labeled"] + out["loss_unlabeled"]).backward()
        >>> int(out["num_unlabeled"])
        32
    """

    _metric_keys = ("accuracy", "logit_gap", "num_queries", "confident_fraction",
                    "num_unlabeled", "crop_length")

    def __init__(
        self,
        reward_model: nn.Module,
        cfg: SURFConfig,
        *,
        unlabeled: TensorDictBase | None = None,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(reward_model)
        self.cfg = cfg
        self.unlabeled = unlabeled
        self.generator = generator if generator is not None else torch.Generator()

    @property
    def out_keys(self) -> list[str]:
        return ["loss_labeled", "loss_unlabeled", *self._metric_keys]

    def _draw_unlabeled(self, n: int) -> TensorDictBase | None:
        pool = self.unlabeled
        if n <= 0 or pool is None or len(pool) == 0:
            return None
        if n <= len(pool):
            idx = torch.randperm(len(pool), generator=self.generator)[:n]
        else:
            idx = torch.randint(len(pool), (n,), generator=self.generator)
        return pool[idx]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = self.tensor_keys
        check_segment_length(tensordict.get(keys.segment_0).batch_size[1], self.cfg)
        length = sample_crop_length(self.cfg, self.generator)
        crop_keys = (keys.segment_0, keys.segment_1)
        labelled = super().forward(temporal_crop(tensordict, length, self.generator,
                                                 segment_keys=crop_keys))

        batch = tensordict.batch_size[0]
        unlabeled = self._draw_unlabeled(self.cfg.unlabeled_ratio * batch)
        if unlabeled is None:
            loss_u = torch.zeros((), device=labelled["loss_reward"].device)
            fraction, num_u = torch.tensor(float("nan")), 0
        else:
            check_segment_length(unlabeled.get(keys.segment_0).batch_size[1], self.cfg)
            ret0, ret1 = self._segment_returns(
                temporal_crop(unlabeled, length, self.generator, segment_keys=crop_keys))
            loss_u, mask = pseudo_label_loss(ret0, ret1, self.cfg.confidence)
            loss_u = self.cfg.loss_weight * loss_u
            fraction, num_u = mask.float().mean(), len(unlabeled)
        return TensorDict(
            loss_labeled=labelled["loss_reward"],
            loss_unlabeled=loss_u,
            accuracy=labelled["accuracy"],
            logit_gap=labelled["logit_gap"],
            num_queries=labelled["num_queries"],
            confident_fraction=fraction,
            num_unlabeled=torch.tensor(num_u),
            crop_length=torch.tensor(length),
            batch_size=[],
        )


def surf_loss(cfg: SURFConfig, kind: str, segment_length: int,
              seed: int) -> Callable[[nn.Module], SURFLoss]:
    """The reward-loss factory of a SURF run (for ``build_parts(make_reward_loss=...)``).

    The loss gets its own generator, seeded ``seed + 1``: a separate stream keeps the query
    shuffling identical to PEBBLE's for the same seed.

    Args:
        cfg: SURF's values.
        kind: the run's feedback kind (SURF learns from preferences).
        segment_length: the stored segments' length (at least ``cfg.crop_max``).
        seed: the run's seed.

    Raises:
        ValueError: for scalar feedback, or segments shorter than ``crop_max``.
    """
    if kind != "preference":
        raise ValueError(f"SURF learns from preferences; got feedback={kind!r}.")
    check_segment_length(segment_length, cfg)
    return lambda reward_model: SURFLoss(reward_model, cfg,
                                         generator=torch.Generator().manual_seed(seed + 1))


def _pairs_to_state(pairs: TensorDictBase) -> dict[str, dict[str, torch.Tensor]]:
    return {name: {leaf: pairs.get((name, leaf)) for leaf in ("observation", "action")}
            for name in ("segment_0", "segment_1")}


def _pairs_from_state(state: dict[str, dict[str, torch.Tensor]]) -> TensorDict:
    segments = {name: TensorDict(leaves, batch_size=leaves["observation"].shape[:2])
                for name, leaves in state.items()}
    return TensorDict(segments, batch_size=segments["segment_0"].batch_size[:1])


class SURFTrainer(HumanInTheLoopTrainer):
    """PEBBLE (or SDP + PEBBLE) whose reward model trains with SURF's loss.

    :meth:`after_answers` keeps ``unlabeled_ratio`` unlabeled pairs per answered query,
    drawn from the query pool (observation and action only) and kept on the trainer's
    device. They never enter the feedback store and never count toward the budget; they
    are saved with each checkpoint.
    :meth:`build` hands in a :class:`SURFLoss` reading them as the reward loss. The trainer's
    ``segment_length`` must be at least ``crop_max`` (the paper collects 60 steps).
    Unlike the loop's own losses, SURF's scores the same labelled batch with every member
    (no ``member_batches``: its crop and its unlabeled draw are per batch), where SURF's
    reference draws one permutation per member.

    Args:
        *args, **kwargs: as :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`.
        method_cfg: SURF's values.
    """

    def __init__(self, *args: Any, method_cfg: SURFConfig | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method_cfg = method_cfg or SURFConfig()
        if not isinstance(self.reward_loss, SURFLoss):
            raise TypeError("SURFTrainer trains with SURFLoss: build it with SURFTrainer.build "
                            "or hand in build_parts(..., make_reward_loss=surf_loss(...)).")
        self.unlabeled: TensorDict | None = None

    @classmethod
    def build(cls, env_id: str, sac_cfg: Any, fb_cfg: Any, *args: Any,
              method_cfg: SURFConfig | None = None, seed: int = 0,
              parts: dict[str, Any] | None = None, **kwargs: Any) -> SURFTrainer:
        """PEBBLE's parts with :class:`SURFLoss` as the reward loss; arguments as
        :meth:`~sdp_torchrl.loop.HumanInTheLoopTrainer.build`.

        Raises:
            ValueError: for scalar feedback, or segments shorter than ``crop_max``.
        """
        method_cfg = method_cfg or SURFConfig()
        loss = surf_loss(method_cfg, fb_cfg.queries.kind, fb_cfg.queries.segment_length, seed)
        return super().build(env_id, sac_cfg, fb_cfg, *args, seed=seed,
                             parts={"make_reward_loss": loss, **(parts or {})},
                             method_cfg=method_cfg, **kwargs)

    def after_answers(self, queries: TensorDictBase, answers: TensorDictBase) -> None:
        n = self.method_cfg.unlabeled_ratio * len(queries)
        if n <= 0:
            return
        fresh = self.pool.sample_pairs(n)
        # observation/action only, on the reward model's device (the pool is on the CPU):
        # moved once here rather than at every reward-model step.
        fresh = _pairs_from_state(_pairs_to_state(fresh)).to(self.device)
        self.unlabeled = fresh if self.unlabeled is None else torch.cat([self.unlabeled, fresh])
        self.reward_loss.unlabeled = self.unlabeled

    def extra_state(self) -> dict[str, Any]:
        return {"unlabeled": None if self.unlabeled is None else _pairs_to_state(self.unlabeled),
                "loss_generator": self.reward_loss.generator.get_state()}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        pairs = state.get("unlabeled")
        self.unlabeled = None if pairs is None else _pairs_from_state(pairs).to(self.device)
        self.reward_loss.unlabeled = self.unlabeled
        if "loss_generator" in state:
            self.reward_loss.generator.set_state(state["loss_generator"])
