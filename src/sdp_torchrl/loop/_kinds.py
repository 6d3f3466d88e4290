"""Preference or scalar feedback: the four places where the loop differs, in one object."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import LossModule

from sdp_torchrl.feedback import (
    QueryPool,
    ScriptedScalarTeacher,
    Teacher,
    make_teacher,
    select_preference_queries,
    select_scalar_queries,
)
from sdp_torchrl.rewards import BradleyTerryLoss, RatingMSELoss, RewardEnsemble


@dataclass(frozen=True)
class FeedbackKind:
    """What a kind of feedback decides: the reward loss, the default teacher, how queries
    are drawn, and whether reward training may stop early on accuracy.

    Attributes:
        name: ``"preference"`` or ``"scalar"`` (``QueryConfig.kind``).
    """

    name: str

    @property
    def is_preference(self) -> bool:
        return self.name == "preference"

    def reward_loss(self, reward_model: RewardEnsemble) -> LossModule:
        """Bradley-Terry for preferences, MSE for ratings; each member on its own batches
        (``member_batches``), as the PEBBLE reference trains."""
        loss = BradleyTerryLoss if self.is_preference else RatingMSELoss
        return loss(reward_model, member_batches=True)

    def default_teacher(self, preset: str, segment_length: int, seed: int) -> Teacher:
        """The scripted preference ``preset`` (B-Pref's teachers), or the scalar oracle."""
        if self.is_preference:
            return make_teacher(preset, segment_length=segment_length, seed=seed)
        return ScriptedScalarTeacher()

    def draw_queries(self, pool: QueryPool, reward_model: RewardEnsemble, n: int, *,
                     candidates: int, sampling: str,
                     generator: torch.Generator | None = None) -> TensorDictBase:
        """``n`` queries picked by ``sampling`` among ``candidates`` drawn from the pool:
        segment pairs (``segment_0``, ``segment_1``) or single segments (``segment``)."""
        if self.is_preference:
            drawn = pool.sample_pairs(candidates)
            idx = select_preference_queries(drawn, reward_model, n, sampling, generator=generator)
        else:
            segments = pool.sample_segments(candidates)
            drawn = TensorDict({"segment": segments}, batch_size=segments.batch_size[:1])
            idx = select_scalar_queries(drawn, reward_model, n, sampling, generator=generator)
        return drawn[idx]

    def stop_accuracy(self, threshold: float | None) -> float | None:
        """Early stopping on accuracy applies to preferences; a rating loss has none."""
        return threshold if self.is_preference else None


FEEDBACK_KINDS: dict[str, FeedbackKind] = {
    name: FeedbackKind(name) for name in ("preference", "scalar")}


def feedback_kind(name: str) -> FeedbackKind:
    """The :class:`FeedbackKind` called ``name``.

    Raises:
        ValueError: for a name that is neither ``"preference"`` nor ``"scalar"``.
    """
    try:
        return FEEDBACK_KINDS[name]
    except KeyError:
        raise ValueError(f"Unknown feedback {name!r}; choose one of "
                         f"{sorted(FEEDBACK_KINDS)}.") from None

