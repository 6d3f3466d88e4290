"""Preference or scalar feedback: the four places where the loop differs, as one entry each."""

from __future__ import annotations

from collections.abc import Callable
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
    """What a kind of feedback decides, as data: the trainer calls these and has no ``if``
    on the kind.

    Attributes:
        name: the ``QueryConfig.kind`` value.
        reward_loss: ``(reward_model) -> loss``, the reward-model loss.
        default_teacher: ``(preset, segment_length, seed) -> teacher``, the teacher when
            none is handed in (``preset`` is ``QueryConfig.teacher``).
        draw_queries: ``(pool, reward_model, n, *, candidates, sampling, generator) ->
            queries``: ``n`` queries picked by ``sampling`` among ``candidates`` drawn from
            the pool.
        stops_on_accuracy: whether reward training may stop early once its accuracy passes
            ``RewardModelConfig.stop_accuracy`` (a loss without an accuracy cannot).
    """

    name: str
    reward_loss: Callable[[RewardEnsemble], LossModule]
    default_teacher: Callable[[str, int, int], Teacher]
    draw_queries: Callable[..., TensorDictBase]
    stops_on_accuracy: bool

    def stop_accuracy(self, threshold: float | None) -> float | None:
        """``threshold`` where this kind stops early on accuracy, else None."""
        return threshold if self.stops_on_accuracy else None


def _preference_loss(reward_model: RewardEnsemble) -> LossModule:
    # Each member on its own batches (member_batches), as the PEBBLE reference trains.
    return BradleyTerryLoss(reward_model, member_batches=True)


def _rating_loss(reward_model: RewardEnsemble) -> LossModule:
    return RatingMSELoss(reward_model, member_batches=True)


def _preference_teacher(preset: str, segment_length: int, seed: int) -> Teacher:
    """The scripted preference ``preset`` (B-Pref's teachers)."""
    return make_teacher(preset, segment_length=segment_length, seed=seed)


def _scalar_teacher(preset: str, segment_length: int, seed: int) -> Teacher:
    """The scalar oracle (the presets are preference teachers)."""
    return ScriptedScalarTeacher()


def _draw_pairs(pool: QueryPool, reward_model: RewardEnsemble, n: int, *, candidates: int,
                sampling: str, generator: torch.Generator | None = None) -> TensorDictBase:
    """Segment pairs (``segment_0``, ``segment_1``)."""
    drawn = pool.sample_pairs(candidates)
    return drawn[select_preference_queries(drawn, reward_model, n, sampling, generator=generator)]


def _draw_segments(pool: QueryPool, reward_model: RewardEnsemble, n: int, *, candidates: int,
                   sampling: str, generator: torch.Generator | None = None) -> TensorDictBase:
    """Single segments (``segment``)."""
    segments = pool.sample_segments(candidates)
    drawn = TensorDict({"segment": segments}, batch_size=segments.batch_size[:1])
    return drawn[select_scalar_queries(drawn, reward_model, n, sampling, generator=generator)]


FEEDBACK_KINDS: dict[str, FeedbackKind] = {kind.name: kind for kind in (
    FeedbackKind("preference", _preference_loss, _preference_teacher, _draw_pairs,
                 stops_on_accuracy=True),
    FeedbackKind("scalar", _rating_loss, _scalar_teacher, _draw_segments,
                 stops_on_accuracy=False),
)}


def feedback_kind(name: str) -> FeedbackKind:
    """The :class:`FeedbackKind` called ``name``.

    Raises:
        ValueError: for a name that is not in :data:`FEEDBACK_KINDS`.
    """
    try:
        return FEEDBACK_KINDS[name]
    except KeyError:
        raise ValueError(f"Unknown feedback {name!r}; choose one of "
                         f"{sorted(FEEDBACK_KINDS)}.") from None
