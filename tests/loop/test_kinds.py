"""The feedback kind: preference and scalar feedback differ in loss, teacher, queries and
early stopping, and only there."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import QueryPool, ScriptedPreferenceTeacher, ScriptedScalarTeacher
from sdp_torchrl.loop import feedback_kind
from sdp_torchrl.rewards import BradleyTerryLoss, RatingMSELoss, RewardEnsemble


def _pool() -> QueryPool:
    n = 200
    pool = QueryPool(n, segment_length=10, seed=0)
    pool.extend(TensorDict({
        "observation": torch.randn(n, 3), "action": torch.randn(n, 1),
        ("next", "reward"): torch.rand(n, 1),
        ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
        ("collector", "traj_ids"): torch.arange(n) // 100}, batch_size=[n]))
    return pool


@pytest.mark.parametrize("name, loss, teacher, keys", [
    ("preference", BradleyTerryLoss, ScriptedPreferenceTeacher, {"segment_0", "segment_1"}),
    ("scalar", RatingMSELoss, ScriptedScalarTeacher, {"segment"})])
def test_each_kind_builds_its_loss_teacher_and_queries(name, loss, teacher, keys):
    kind = feedback_kind(name)
    model = RewardEnsemble(3, 1, num_members=2, hidden_sizes=(8,))
    built = kind.reward_loss(model)
    assert type(built) is loss and built.member_batches
    assert isinstance(kind.default_teacher("oracle", 10, seed=0), teacher)
    queries = kind.draw_queries(_pool(), model, 3, candidates=12, sampling="disagreement",
                                generator=torch.Generator().manual_seed(0))
    assert queries.batch_size == torch.Size([3]) and set(queries.keys()) == keys
    assert kind.stop_accuracy(0.97) == (0.97 if name == "preference" else None)


def test_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match=r"Unknown feedback 'ratings'.*\['preference', 'scalar'\]"):
        feedback_kind("ratings")
