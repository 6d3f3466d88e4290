"""Reward losses against values computed by hand with a reward model whose output we set."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from sdp_torchrl.rewards import BradleyTerryLoss, PretrainMSELoss, RatingMSELoss, RewardEnsemble


class LinearMembers(nn.Module):
    """Member m's reward is ``scale[m] * observation[..., 0]`` (actions ignored)."""

    def __init__(self, scales: list[float]) -> None:
        super().__init__()
        self.scale = nn.Parameter(torch.tensor(scales))

    @property
    def num_members(self) -> int:
        return len(self.scale)

    def member_rewards(self, observation: torch.Tensor, action: torch.Tensor, *,
                       per_member: bool = False) -> torch.Tensor:
        if per_member:  # [M, *b, d]: member m scores row m only
            scale = self.scale.view(-1, *([1] * (observation.dim() - 1)))
            return (observation[..., :1] * scale).squeeze(-1).movedim(0, -1)
        return observation[..., :1] * self.scale


def _segment(per_step: list[list[float]]) -> TensorDict:
    """A [B, T] segment whose observation[..., 0] holds the given per-step values."""
    obs = torch.tensor(per_step).unsqueeze(-1)
    b, t = obs.shape[:2]
    return TensorDict(observation=obs, action=torch.zeros(b, t, 1), batch_size=[b, t])


def _bt_td(steps0, steps1, label, **extra) -> TensorDict:
    return TensorDict(segment_0=_segment(steps0), segment_1=_segment(steps1),
                      label=torch.tensor(label), batch_size=[len(label)], **extra)


def _ce(r0: float, r1: float, y: float) -> float:
    """Cross-entropy of softmax([r0, r1]) against [1 - y, y], by hand."""
    log_z = math.log(math.exp(r0) + math.exp(r1))
    return -((1 - y) * (r0 - log_z) + y * (r1 - log_z))


# --------------------------------------------------------------------- Bradley-Terry
def test_bt_tie_with_equal_returns_is_log2():
    loss = BradleyTerryLoss(LinearMembers([1.0]))
    out = loss(_bt_td([[0.3, 0.2]], [[0.1, 0.4]], [0.5]))
    assert out["loss_reward"].item() == pytest.approx(math.log(2))
    assert math.isnan(out["accuracy"].item())  # no decisive query to score


def test_bt_soft_and_hard_labels_by_hand():
    # Segment returns for scale 1: query 0 -> (1.0, 3.0), query 1 -> (2.0, 0.5), query 2 ->
    # (0.0, 1.0) with a tie label (must not be rounded to a class).
    loss = BradleyTerryLoss(LinearMembers([1.0]))
    out = loss(_bt_td([[0.5, 0.5], [1.0, 1.0], [0.0, 0.0]],
                      [[1.0, 2.0], [0.25, 0.25], [0.5, 0.5]], [1.0, 1.0, 0.5]))
    expected = (_ce(1.0, 3.0, 1.0) + _ce(2.0, 0.5, 1.0) + _ce(0.0, 1.0, 0.5)) / 3
    assert out["loss_reward"].item() == pytest.approx(expected, rel=1e-6)
    # Decisive queries: 0 is ranked right, 1 wrong; the tie is excluded.
    assert out["accuracy"].item() == pytest.approx(0.5)
    assert out["logit_gap"].item() == pytest.approx((2.0 + 1.5 + 1.0) / 3)
    assert out["num_queries"].item() == 3


def test_bt_mean_over_members():
    scales = [1.0, -1.0, 2.0]
    loss = BradleyTerryLoss(LinearMembers(scales))
    steps0, steps1, labels = [[0.5, 0.5], [1.0, 0.0]], [[1.0, 1.0], [0.0, 0.0]], [1.0, 0.0]
    out = loss(_bt_td(steps0, steps1, labels))
    per_member = []
    for s in scales:
        ces = [_ce(s * sum(a), s * sum(b), y) for a, b, y in zip(steps0, steps1, labels, strict=True)]
        per_member.append(sum(ces) / len(ces))
    assert out["loss_reward"].item() == pytest.approx(sum(per_member) / 3, rel=1e-6)
    # Members 1 and 3 rank both queries right, member 2 (negated) both wrong.
    assert out["accuracy"].item() == pytest.approx(2 / 3)


def test_bt_mask_drops_queries_and_all_false_gives_zero():
    model = LinearMembers([1.0])
    loss = BradleyTerryLoss(model)
    steps0, steps1 = [[0.0, 1.0], [5.0, 5.0]], [[2.0, 0.0], [0.0, 0.0]]
    out = loss(_bt_td(steps0, steps1, [1.0, 1.0], mask=torch.tensor([True, False])))
    assert out["loss_reward"].item() == pytest.approx(_ce(1.0, 2.0, 1.0), rel=1e-6)
    assert out["num_queries"].item() == 1
    assert out["accuracy"].item() == 1.0

    out = loss(_bt_td(steps0, steps1, [1.0, 1.0], mask=torch.tensor([False, False])))
    assert out["loss_reward"].item() == 0.0
    out["loss_reward"].backward()
    assert model.scale.grad is not None and torch.equal(model.scale.grad, torch.zeros(1))


def test_bt_label_with_trailing_dim_and_bad_shape():
    loss = BradleyTerryLoss(LinearMembers([1.0]))
    td = _bt_td([[0.0]], [[1.0]], [[1.0]])
    assert td["label"].shape == (1, 1)
    assert loss(td)["loss_reward"].item() == pytest.approx(_ce(0.0, 1.0, 1.0), rel=1e-6)
    td = TensorDict(segment_0=_segment([[0.0]]), segment_1=_segment([[1.0]]),
                    label=torch.ones(1, 2), batch_size=[1])
    with pytest.raises(ValueError, match="label"):
        loss(td)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        loss(_bt_td([[0.0]], [[1.0]], [2.0]))


def test_bt_set_keys_renames_label_and_segments():
    loss = BradleyTerryLoss(LinearMembers([1.0]))
    loss.set_keys(label="pref", segment_0="left")
    td = TensorDict(left=_segment([[0.0]]), segment_1=_segment([[1.0]]),
                    pref=torch.tensor([0.0]), batch_size=[1])
    assert loss(td)["loss_reward"].item() == pytest.approx(_ce(0.0, 1.0, 0.0), rel=1e-6)
    assert "pref" in loss.in_keys and ("left", "observation") in loss.in_keys
    with pytest.raises(KeyError, match="pref"):
        loss(_bt_td([[0.0]], [[1.0]], [0.0]))  # "pref" is missing now
    with pytest.raises(ValueError, match="not an accepted"):
        loss.set_keys(rating="x")


def test_bt_with_real_ensemble_trains():
    torch.manual_seed(0)
    model = RewardEnsemble(2, 1, num_members=2, hidden_sizes=(16,))
    loss = BradleyTerryLoss(model)
    seg = lambda: TensorDict(observation=torch.randn(16, 4, 2),  # noqa: E731
                             action=torch.randn(16, 4, 1), batch_size=[16, 4])
    td = TensorDict(segment_0=seg(), segment_1=seg(), batch_size=[16])
    # Prefer the segment with larger summed observation[..., 0].
    td["label"] = (td["segment_1", "observation"][..., 0].sum(-1)
                   > td["segment_0", "observation"][..., 0].sum(-1)).float()
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    first = loss(td)["loss_reward"].item()
    for _ in range(30):
        opt.zero_grad()
        loss(td)["loss_reward"].backward()
        opt.step()
    out = loss(td)
    assert out["loss_reward"].item() < 0.5 * first
    assert out["accuracy"].item() > 0.9


# --------------------------------------------------------------------- gradients
@pytest.mark.parametrize("make", ["bt", "rating", "pretrain"])
def test_gradients_reach_only_the_reward_model(make):
    model = LinearMembers([0.5, 1.5])
    outsider = nn.Parameter(torch.ones(1))
    obs = torch.randn(3, 2, 1)
    if make == "bt":
        loss = BradleyTerryLoss(model)
        td = TensorDict(segment_0=TensorDict(observation=obs, action=torch.zeros(3, 2, 1),
                                             batch_size=[3, 2]),
                        segment_1=_segment([[1.0, 2.0]] * 3), label=torch.tensor([0.0, 0.5, 1.0]),
                        batch_size=[3])
    elif make == "rating":
        loss = RatingMSELoss(model)
        td = TensorDict(segment=TensorDict(observation=obs, action=torch.zeros(3, 2, 1),
                                           batch_size=[3, 2]),
                        rating=torch.tensor([1.0, 2.0, 3.0]), batch_size=[3])
    else:
        loss = PretrainMSELoss(model, r_min=0.0)
        td = TensorDict(observation=obs, action=torch.zeros(3, 2, 1), batch_size=[3, 2])
    assert [p for p in loss.parameters()] == [model.scale]
    (loss(td)["loss_reward"] + 0 * outsider.sum()).backward()
    assert model.scale.grad is not None and model.scale.grad.abs().sum() > 0
    assert outsider.grad is None or torch.equal(outsider.grad, torch.zeros(1))
    assert not obs.requires_grad and obs.grad is None
    # Metrics are detached: only loss_* entries carry graphs.
    out = loss(td)
    assert all(not v.requires_grad for k, v in out.items() if not k.startswith("loss_"))


# --------------------------------------------------------------------- rating MSE
def test_rating_mse_by_hand_with_members_and_mask():
    loss = RatingMSELoss(LinearMembers([1.0, 3.0]))
    seg = _segment([[1.0, 1.0], [0.5, 0.0], [9.0, 9.0]])  # sums 2.0, 0.5, 18.0
    td = TensorDict(segment=seg, rating=torch.tensor([1.0, 2.0, 0.0]),
                    mask=torch.tensor([True, True, False]), batch_size=[3])
    out = loss(td)
    member1 = ((2.0 - 1.0) ** 2 + (0.5 - 2.0) ** 2) / 2
    member2 = ((6.0 - 1.0) ** 2 + (1.5 - 2.0) ** 2) / 2
    assert out["loss_reward"].item() == pytest.approx((member1 + member2) / 2, rel=1e-6)
    assert out["pred_mean"].item() == pytest.approx((2.0 + 0.5 + 6.0 + 1.5) / 4)
    assert out["num_queries"].item() == 2


def test_rating_set_keys():
    loss = RatingMSELoss(LinearMembers([1.0]))
    loss.set_keys(rating="score")
    td = TensorDict(segment=_segment([[1.0, 2.0]]), score=torch.tensor([[1.0]]), batch_size=[1])
    assert loss(td)["loss_reward"].item() == pytest.approx(4.0)


# --------------------------------------------------------------------- SDP pre-training
def test_pretrain_per_transition_by_hand():
    loss = PretrainMSELoss(LinearMembers([1.0, 2.0]), r_min=0.5)
    td = TensorDict(observation=torch.tensor([[1.0], [0.0], [3.0]]), action=torch.zeros(3, 1),
                    batch_size=[3])
    out = loss(td)
    member1 = ((1.0 - 0.5) ** 2 + (0.0 - 0.5) ** 2 + (3.0 - 0.5) ** 2) / 3
    member2 = ((2.0 - 0.5) ** 2 + (0.0 - 0.5) ** 2 + (6.0 - 0.5) ** 2) / 3
    assert out["loss_reward"].item() == pytest.approx((member1 + member2) / 2, rel=1e-6)
    assert out["pred_mean"].item() == pytest.approx((1 + 0 + 3 + 2 + 0 + 6) / 6)

    # A stored pseudo-label replaces the constant; a mask drops transitions.
    td["reward"] = torch.tensor([[1.0], [0.0], [0.0]])
    td["mask"] = torch.tensor([True, True, False])
    out = loss(td)
    member1 = (0.0 + 0.0) / 2
    member2 = ((2.0 - 1.0) ** 2 + 0.0) / 2
    assert out["loss_reward"].item() == pytest.approx((member1 + member2) / 2, rel=1e-6)


def test_pretrain_segment_sum_by_hand():
    loss = PretrainMSELoss(LinearMembers([1.0]), r_min=0.25, form="segment_sum")
    seg = _segment([[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])  # sums 2.0 and 0.0, T = 4
    out = loss(seg)
    expected = ((2.0 - 4 * 0.25) ** 2 + (0.0 - 4 * 0.25) ** 2) / 2
    assert out["loss_reward"].item() == pytest.approx(expected, rel=1e-6)
    assert out["pred_mean"].item() == pytest.approx(2.0 / 8)  # per step
    # Unlike per_transition: a segment with the right sum but wrong steps costs nothing.
    flat = _segment([[0.5, 0.0, 0.5, 0.0]])
    assert loss(flat)["loss_reward"].item() == pytest.approx(0.0, abs=1e-12)
    per_t = PretrainMSELoss(LinearMembers([1.0]), r_min=0.25)
    assert per_t(flat)["loss_reward"].item() == pytest.approx(0.0625, rel=1e-6)


def test_pretrain_checks_r_min_against_the_output_activation():
    model = RewardEnsemble(2, 1, hidden_sizes=(4,), output_activation="tanh")
    td = TensorDict(observation=torch.randn(5, 2), action=torch.randn(5, 1), batch_size=[5])
    PretrainMSELoss(model, r_min=0.0)(td)
    loss = PretrainMSELoss(model, r_min=-1.0)
    with pytest.raises(ValueError, match="r_min=-1 is outside"):
        loss(td)
    model.set_output_activation("identity", reason="rescaled")
    loss(td)  # fine once the output is unbounded
    with pytest.raises(ValueError, match="form"):
        PretrainMSELoss(model, r_min=0.0, form="segments")


def test_pretrain_drives_real_ensemble_to_r_min():
    torch.manual_seed(0)
    model = RewardEnsemble(3, 1, num_members=3, hidden_sizes=(32, 32))
    loss = PretrainMSELoss(model, r_min=0.0)
    td = TensorDict(observation=torch.randn(64, 3), action=torch.randn(64, 1), batch_size=[64])
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(100):
        opt.zero_grad()
        loss(td)["loss_reward"].backward()
        opt.step()
    assert loss(td)["loss_reward"].item() < 1e-3
    assert model(td)["learned_reward"].abs().max() < 0.1


def test_bt_segments_of_different_lengths():
    loss = BradleyTerryLoss(LinearMembers([1.0]))
    td = TensorDict(segment_0=_segment([[1.0, 1.0]]), segment_1=_segment([[0.5, 0.5, 0.5]]),
                    label=torch.tensor([0.0]), batch_size=[1])
    assert loss(td)["loss_reward"].item() == pytest.approx(_ce(2.0, 1.5, 0.0), rel=1e-6)


# ------------------------------------------------------- one batch per member
def test_bt_member_batches_score_each_members_own_queries_by_hand():
    # Three queries per member (B != M, so a missing transpose cannot line up by chance).
    # Member 0 (scale 1): returns (1, 2), (1, 0), (0, 3), labels 1, 0, 0.5, all kept.
    # Member 1 (scale -2): returns (-0.5, -1), (-36, 0), (-2, -2), labels 0, 1, 1, the last masked.
    scales = [1.0, -2.0]
    loss = BradleyTerryLoss(LinearMembers(scales), member_batches=True)
    rows = [([[0.5, 0.5], [1.0, 0.0], [0.0, 0.0]], [[1.0, 1.0], [0.0, 0.0], [1.5, 1.5]],
             [1.0, 0.0, 0.5], [True, True, True]),
            ([[0.25, 0.0], [9.0, 9.0], [0.5, 0.5]], [[0.0, 0.5], [0.0, 0.0], [0.5, 0.5]],
             [0.0, 1.0, 1.0], [True, True, False])]
    td = torch.stack([_bt_td(s0, s1, y, mask=torch.tensor(m)) for s0, s1, y, m in rows])
    assert td.batch_size == (2, 3)
    out = loss(td)
    member0 = (_ce(1.0, 2.0, 1.0) + _ce(1.0, 0.0, 0.0) + _ce(0.0, 3.0, 0.5)) / 3
    member1 = (_ce(-0.5, -1.0, 0.0) + _ce(-36.0, 0.0, 1.0)) / 2
    assert out["loss_reward"].item() == pytest.approx((member0 + member1) / 2, rel=1e-6)
    # Decisive kept pairs: member 0's first two (both right), member 1's two (both right).
    assert out["accuracy"].item() == pytest.approx(1.0)
    assert out["logit_gap"].item() == pytest.approx((1 + 1 + 3 + 0.5 + 36) / 5)
    assert out["num_queries"].item() == 2  # 5 kept over 2 members, per member (floor)
    # Swapping the members' rows changes the loss: each member scores only its own row.
    swapped = loss(torch.stack([td[1], td[0]]))
    assert swapped["loss_reward"].item() != pytest.approx(out["loss_reward"].item(), rel=1e-3)


def test_bt_member_batches_equal_the_shared_loss_when_every_member_gets_the_same_rows():
    model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,), num_members=3)
    def seg():
        return TensorDict(observation=torch.randn(5, 4, 3), action=torch.randn(5, 4, 1),
                          batch_size=[5, 4])

    td = TensorDict(segment_0=seg(), segment_1=seg(), label=torch.tensor([0., 1., .5, 1., 0.]),
                    mask=torch.tensor([True, True, True, False, True]), batch_size=[5])
    shared = BradleyTerryLoss(model)(td)
    per_member = BradleyTerryLoss(model, member_batches=True)(torch.stack([td] * 3))
    for key in ("loss_reward", "accuracy", "logit_gap", "num_queries"):
        assert per_member[key].item() == pytest.approx(shared[key].item(), rel=1e-5), key


def test_member_batches_need_one_row_per_member():
    loss = BradleyTerryLoss(LinearMembers([1.0, 2.0]), member_batches=True)
    with pytest.raises(ValueError, match="one row of queries per member"):
        loss(_bt_td([[0.5]], [[1.0]], [1.0]))
    class SharedOnly(nn.Module):  # member_rewards, but no num_members
        def member_rewards(self, observation, action):
            return observation

    with pytest.raises(TypeError, match="num_members"):
        BradleyTerryLoss(SharedOnly(), member_batches=True)


def test_rating_mse_member_batches_by_hand():
    loss = RatingMSELoss(LinearMembers([1.0, 3.0]), member_batches=True)
    member0 = TensorDict(segment=_segment([[1.0, 1.0], [0.5, 0.0]]),  # sums 2.0, 0.5
                         rating=torch.tensor([1.0, 2.0]), batch_size=[2])
    member1 = TensorDict(segment=_segment([[9.0, 9.0], [0.5, 0.5]]),  # sums 18, 1 -> x3
                         rating=torch.tensor([0.0, 2.0]), batch_size=[2])
    out = loss(torch.stack([member0, member1]))
    expected0 = ((2.0 - 1.0) ** 2 + (0.5 - 2.0) ** 2) / 2
    expected1 = ((54.0 - 0.0) ** 2 + (3.0 - 2.0) ** 2) / 2
    assert out["loss_reward"].item() == pytest.approx((expected0 + expected1) / 2, rel=1e-6)
    assert out["pred_mean"].item() == pytest.approx((2.0 + 0.5 + 54.0 + 3.0) / 4)
    assert out["num_queries"].item() == 2
