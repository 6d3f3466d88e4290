"""fit_reward_model: one random order of the labels per member with member_batches (as the
PEBBLE reference draws them), one shared order otherwise."""

from __future__ import annotations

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
