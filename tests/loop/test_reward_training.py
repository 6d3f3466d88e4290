"""fit_reward_model: one random order of the labels per member with member_batches (as the
PEBBLE reference draws them), one shared order otherwise."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.loop import fit_reward_model
from sdp_torchrl.rewards import BradleyTerryLoss, RewardEnsemble


class RecordingLoss(BradleyTerryLoss):
    """Bradley-Terry that records which queries each call saw."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.seen: list[torch.Tensor] = []

    def forward(self, tensordict):
        self.seen.append(tensordict["query_id"].clone())
        return super().forward(tensordict)


def _labels(n: int) -> TensorDict:
    def seg():
        return TensorDict(observation=torch.randn(n, 4, 3), action=torch.randn(n, 4, 1),
                          batch_size=[n, 4])

    return TensorDict(segment_0=seg(), segment_1=seg(), label=torch.randint(0, 2, (n,)).float(),
                      query_id=torch.arange(n), batch_size=[n])


def _fit(member_batches: bool) -> RecordingLoss:
    model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,), num_members=3)
    loss = RecordingLoss(model, member_batches=member_batches)
    optim = torch.optim.Adam(model.parameters(), lr=1e-3)
    fit_reward_model(loss, optim, _labels(40), max_epochs=1, batch_size=16, stop_accuracy=None,
                     generator=torch.Generator().manual_seed(0))
    return loss


def test_each_member_passes_over_every_label_in_its_own_order():
    loss = _fit(member_batches=True)
    assert [tuple(ids.shape) for ids in loss.seen] == [(3, 16), (3, 16), (3, 8)]
    epoch = torch.cat(loss.seen, dim=1)  # [members, labels]
    for member_order in epoch:
        assert sorted(member_order.tolist()) == list(range(40))
    assert not torch.equal(epoch[0], epoch[1]) and not torch.equal(epoch[1], epoch[2])


def test_shared_batches_give_every_member_the_same_queries():
    loss = _fit(member_batches=False)
    assert [tuple(ids.shape) for ids in loss.seen] == [(16,), (16,), (8,)]
    assert sorted(torch.cat(loss.seen).tolist()) == list(range(40))


def test_the_epoch_loss_weighs_each_step_by_its_queries_per_member():
    # lr = 0: the model never moves, so the epoch's loss, averaged over steps by their
    # batch sizes (16, 16, 8), is the full-set loss, each member having seen every label.
    model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,), num_members=3)
    labels = _labels(40)
    optim = torch.optim.Adam(model.parameters(), lr=0.0)
    metrics = fit_reward_model(BradleyTerryLoss(model, member_batches=True), optim, labels,
                               max_epochs=2, batch_size=16, stop_accuracy=None,
                               generator=torch.Generator().manual_seed(1))
    full = BradleyTerryLoss(model)(labels)
    assert metrics["reward_model/epochs"] == 2
    assert metrics["reward_model/loss"] == pytest.approx(full["loss_reward"].item(), rel=1e-5)
    assert metrics["reward_model/accuracy"] == pytest.approx(full["accuracy"].item(), rel=1e-5)


def test_member_batches_stop_early_on_accuracy():
    model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,), num_members=3)
    labels = _labels(40)
    labels["label"] = (labels["segment_1", "observation"][..., 0].sum(-1)
                       > labels["segment_0", "observation"][..., 0].sum(-1)).float()
    optim = torch.optim.Adam(model.parameters(), lr=1e-2)
    metrics = fit_reward_model(BradleyTerryLoss(model, member_batches=True), optim, labels,
                               max_epochs=200, batch_size=16, stop_accuracy=0.9,
                               generator=torch.Generator().manual_seed(2))
    assert metrics["reward_model/accuracy"] > 0.9 and metrics["reward_model/epochs"] < 200
