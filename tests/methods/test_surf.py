import math

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods._surf import (
    SURFConfig,
    SURFLoss,
    SURFTrainer,
    pseudo_label_loss,
    sample_crop_length,
    temporal_crop,
)
from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import RunLogger

ENV = "dmc:cartpole-swingup"


def softplus(x: float) -> float:
    return math.log1p(math.exp(x))


def time_coded_pairs(b: int, t: int) -> TensorDict:
    """Observations hold 1000·pair + time, actions -(time): a crop's window is readable."""
    time = torch.arange(t, dtype=torch.float32).expand(b, t)
    obs = (time + 1000 * torch.arange(b).unsqueeze(1)).unsqueeze(-1)

    def seg():
        return TensorDict(observation=obs.clone(), action=-time.unsqueeze(-1).clone(),
                          batch_size=[b, t])

    return TensorDict(segment_0=seg(), segment_1=seg(), label=torch.ones(b), batch_size=[b])


def test_crop_is_a_contiguous_window_drawn_independently_per_segment():
    b, t, length = 300, 60, 50
    pairs = time_coded_pairs(b, t)
    out = temporal_crop(pairs, length, torch.Generator().manual_seed(0))
    starts = []
    for name in ("segment_0", "segment_1"):
        seg = out.get(name)
        assert tuple(seg.batch_size) == (b, length)
        obs = seg.get("observation").squeeze(-1)
        start = obs[:, 0] - 1000 * torch.arange(b)
        # Same pair, consecutive steps, inside [0, 60).
        torch.testing.assert_close(obs, (start.unsqueeze(1) + torch.arange(length)
                                         + 1000 * torch.arange(b).unsqueeze(1)).float())
        # Actions are cropped with the same window as observations.
        torch.testing.assert_close(seg.get("action").squeeze(-1), -(obs % 1000))
        assert start.min() == 0 and start.max() == t - length  # every start reachable
        starts.append(start)
    assert not torch.equal(starts[0], starts[1])  # the two segments shift independently
    assert (starts[0] != starts[1]).float().mean() > 0.8  # about 10/11 when independent
    assert torch.equal(out["label"], pairs["label"])
    assert pairs["segment_0"].batch_size[1] == t  # the input is left alone


def test_crop_rejects_a_window_longer_than_the_segment():
    with pytest.raises(ValueError, match="cannot crop"):
        temporal_crop(time_coded_pairs(2, 40), 45)


def test_crop_length_covers_the_configured_range():
    g = torch.Generator().manual_seed(0)
    lengths = {sample_crop_length(SURFConfig(), g) for _ in range(500)}
    assert lengths == set(range(45, 56))


def test_config_defaults_are_the_paper_values_and_checked():
    cfg = SURFConfig()
    assert (cfg.confidence, cfg.unlabeled_ratio, cfg.loss_weight, cfg.crop_min,
            cfg.crop_max) == (0.99, 4, 1.0, 45, 55)
    with pytest.raises(ValueError):
        SURFConfig(crop_min=56)
    with pytest.raises(ValueError):
        cfg.override(confidence=0.3)


def linear_model(weights: list[float]) -> RewardEnsemble:
    """r̂_m(s, a) = w_m · s: per-step rewards known by hand."""
    model = RewardEnsemble(1, 1, num_members=len(weights), hidden_sizes=(),
                           output_activation="identity")
    with torch.no_grad():
        model.layers[0].weight.zero_()
        model.layers[0].bias.zero_()
        model.layers[0].weight[:, 0, 0] = torch.tensor(weights)
    return model


def constant_pairs(c0: list[float], c1: list[float], t: int = 6) -> TensorDict:
    """Segments whose observation is constant in time: any crop of length L has return
    L · w · c, whatever its start."""
    def seg(c):
        obs = torch.tensor(c).reshape(-1, 1, 1).expand(len(c), t, 1).clone()
        return TensorDict(observation=obs, action=torch.zeros(len(c), t, 1),
                          batch_size=[len(c), t])
    return TensorDict(segment_0=seg(c0), segment_1=seg(c1), batch_size=[len(c0)])


# Crop to 5 of 6 steps; per-step difference d = c1 - c0, members w = (1, 0.5):
# member 0 logits 5·d = (10, -7.5, 2.5, 0), member 1 (5, -3.75, 1.25, 0).
# τ = 0.99 is a logit of ln 99 ≈ 4.6: member 0 trusts pairs 0 and 1, member 1 only pair 0.
D = [2.0, -1.5, 0.5, 0.0]
CFG = SURFConfig(unlabeled_ratio=4, loss_weight=2.0, crop_min=5, crop_max=5)


def surf_loss(model, unlabeled, cfg=CFG):
    return SURFLoss(model, cfg, unlabeled=unlabeled, generator=torch.Generator().manual_seed(0))


def test_unlabeled_loss_is_the_masked_cross_entropy_times_the_weight():
    model = linear_model([1.0, 0.5])
    unlabeled = constant_pairs([0.0] * 4, D)
    labelled = constant_pairs([0.0], [1.0])
    labelled["label"] = torch.ones(1)
    out = surf_loss(model, unlabeled)(labelled)
    # Pseudo-labels follow the sign; the CE of a confident pair is softplus(-|z|);
    # mean over the 4 pairs (unconfident ones count as 0), then over the 2 members.
    member0 = (softplus(-10.0) + softplus(-7.5)) / 4
    member1 = softplus(-5.0) / 4
    expected = 2.0 * (member0 + member1) / 2
    assert out["loss_unlabeled"].item() == pytest.approx(expected, rel=1e-5)
    assert out["confident_fraction"].item() == pytest.approx(3 / 8)
    assert int(out["num_unlabeled"]) == 4 and int(out["crop_length"]) == 5
    # Labelled: one pair preferring segment_1, logits 5 and 2.5.
    assert out["loss_labeled"].item() == pytest.approx(
        (softplus(-5.0) + softplus(-2.5)) / 2, rel=1e-5)
    assert out["accuracy"].item() == 1.0

    # Gradient of member 1's weight: only pair 0 (z = 5 = 5·w·d, d = 2) contributes,
    # dCE/dw = -sigmoid(-5)·5·2; scaled by weight / (members · pairs).
    out["loss_unlabeled"].backward()
    grad = model.layers[0].weight.grad[:, 0, 0]
    sig = 1 / (1 + math.exp(5.0))
    assert grad[1].item() == pytest.approx(2.0 / (2 * 4) * (-sig * 10.0), rel=1e-5)
    sig0, sig1 = 1 / (1 + math.exp(10.0)), 1 / (1 + math.exp(7.5))
    # float32 holds 1 - P ≈ 5e-5 (logit 10) to about 1e-3 relative.
    assert grad[0].item() == pytest.approx(2.0 / 8 * (-sig0 * 10.0 - sig1 * 7.5), rel=1e-3)


def test_pairs_below_the_threshold_contribute_nothing():
    model = linear_model([1.0, 0.5])
    labelled = constant_pairs([0.0], [1.0])
    labelled["label"] = torch.ones(1)
    base = surf_loss(model, constant_pairs([0.0] * 4, D))(labelled)["loss_unlabeled"]
    # Pairs 2 and 3 are unconfident for both members: moving them inside that band changes
    # nothing; making pair 2 confident does.
    moved = surf_loss(model, constant_pairs([0.0] * 4, [2.0, -1.5, -0.8, 0.3]))(labelled)
    assert moved["loss_unlabeled"].item() == pytest.approx(base.item(), rel=1e-6)
    confident = surf_loss(model, constant_pairs([0.0] * 4, [2.0, -1.5, 3.0, 0.0]))(labelled)
    assert confident["loss_unlabeled"].item() > base.item() + 1e-6
    # A threshold of 1 (never reached by a finite logit) switches the term off.
    none = surf_loss(model, constant_pairs([0.0] * 4, D), CFG.override(confidence=1.0))(labelled)
    assert none["loss_unlabeled"].item() == 0.0 and none["confident_fraction"].item() == 0.0


def test_pseudo_labels_are_per_member():
    # Member 0 confident for segment_1, member 1 confident for segment_0: each trains
    # toward its own label, so both CEs are softplus(-6).
    ret0 = torch.tensor([[0.0, 6.0]])
    ret1 = torch.tensor([[6.0, 0.0]])
    loss, mask = pseudo_label_loss(ret0, ret1, 0.99)
    assert mask.tolist() == [[True, True]]
    assert loss.item() == pytest.approx(softplus(-6.0), rel=1e-4)  # float32 log-softmax


def test_ties_still_train_toward_one_half():
    model = linear_model([1.0, 0.5])
    labelled = constant_pairs([0.0], [1.0])
    labelled["label"] = torch.full((1,), 0.5)
    out = surf_loss(model, None)(labelled)
    # CE of target [0.5, 0.5] at logit z: 0.5·softplus(-z) + 0.5·softplus(z).

    def tie(z):
        return 0.5 * softplus(-z) + 0.5 * softplus(z)

    assert out["loss_labeled"].item() == pytest.approx((tie(5.0) + tie(2.5)) / 2, rel=1e-5)
    assert out["loss_unlabeled"].item() == 0.0 and math.isnan(out["confident_fraction"])


def test_unlabeled_draw_is_ratio_times_batch():
    model = RewardEnsemble(1, 1, hidden_sizes=(4,))
    labelled = time_coded_pairs(3, 60)
    out = surf_loss(model, time_coded_pairs(5, 60), SURFConfig())(labelled)
    assert int(out["num_unlabeled"]) == 12  # 4 × 3, with replacement from 5
    assert 45 <= int(out["crop_length"]) <= 55


def test_short_segments_are_rejected():
    model = RewardEnsemble(1, 1, hidden_sizes=(4,))
    with pytest.raises(ValueError, match="crop_max"):
        surf_loss(model, None, SURFConfig())(time_coded_pairs(2, 50))


def test_gradients_reach_only_the_reward_model():
    model = RewardEnsemble(1, 1, hidden_sizes=(8,))
    loss_fn = surf_loss(model, time_coded_pairs(8, 60), SURFConfig(confidence=0.5))
    assert {id(p) for p in loss_fn.parameters()} == {id(p) for p in model.parameters()}
    labelled = time_coded_pairs(2, 60)
    labelled["segment_0", "observation"].requires_grad_(True)
    out = loss_fn(labelled)
    (out["loss_labeled"] + out["loss_unlabeled"]).backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())
    assert out["confident_fraction"].item() == 1.0  # τ = 0.5: every pair counts
    for key in ("accuracy", "confident_fraction", "logit_gap"):
        assert not out[key].requires_grad


def configs(segment_length: int = 60):
    sac = sac_preset(ENV, "preference", "cpu").override(hidden_sizes=(16, 16), batch_size=16)
    fb = feedback_preset(ENV, "preference", scale="cpu").override(
        reward_model={"max_epochs": 3, "hidden_sizes": (16, 16)},
        queries={"segment_length": segment_length, "per_session": 4, "budget": 10},
        schedule={"random_steps": 600, "unsup_steps": 200, "learning_steps": 800,
                  "feedback_frequency": 200, "reset_updates": 5})
    return sac, fb


def make_trainer(run_dir, segment_length: int = 60) -> SURFTrainer:
    sac, fb = configs(segment_length)
    return SURFTrainer.build(ENV, sac, fb, run_dir, RunLogger(run_dir, {}, wandb_mode="disabled"),
                             eval_every=800, eval_episodes=1, progress=False,
                             method_cfg=SURFConfig())


def test_trainer_rejects_segments_shorter_than_the_crop(tmp_path):
    with pytest.raises(ValueError, match="crop_max"):
        make_trainer(tmp_path, segment_length=50)


def test_smoke_run_gathers_unlabeled_pairs_outside_the_budget(tmp_path):
    trainer = make_trainer(tmp_path)
    summary = trainer.train()
    assert summary["steps"] == 1600 and summary["labels"] == 10
    store = FeedbackStore(tmp_path / "feedback")
    assert store.num_labels() == 10 and store.num_queries == 10
    assert len(trainer.unlabeled) == 4 * 10
    assert set(trainer.unlabeled.keys(True, True)) == {
        (s, k) for s in ("segment_0", "segment_1") for k in ("observation", "action")}
    assert trainer.unlabeled["segment_0"].batch_size[1] == 60
    assert trainer.reward_loss.unlabeled is trainer.unlabeled

    # Resume: the unlabeled pairs and the loss's random stream come back from the checkpoint.
    resumed = make_trainer(tmp_path)
    assert resumed.resume()
    assert torch.equal(resumed.unlabeled["segment_1", "observation"],
                       trainer.unlabeled["segment_1", "observation"])
    assert resumed.reward_loss.unlabeled is resumed.unlabeled
    assert torch.equal(resumed.reward_loss.generator.get_state(),
                       trainer.reward_loss.generator.get_state())
