"""The anchor diagnostic adds weight × mean r̂² over freshly drawn prior rows to each
Bradley-Terry step, replays a run's sessions on its own prior rows and labels, and refuses
runs it cannot replay."""

import sys
from pathlib import Path

import pytest
import torch
import yaml
from tensordict import TensorDict

from sdp_torchrl.rewards import BradleyTerryLoss, RewardEnsemble
from tests.experiments.test_reward_coverage import _segment, run  # noqa: F401 (fixture)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "diagnostics"))
import anchor_refit  # noqa: E402  (experiments/diagnostics/ is a folder of scripts)
import reward_coverage  # noqa: E402


def _labels() -> TensorDict:
    return TensorDict({"segment_0": _segment(-1.0, 1.0), "segment_1": _segment(-1.0, 5.0),
                       "label": torch.ones(1, 1)}, batch_size=[1])


def test_the_anchor_term_is_weight_times_the_mean_square_over_drawn_prior_rows():
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1, num_members=2, hidden_sizes=(8,), output_activation="tanh")
    prior = TensorDict({"observation": torch.randn(50, 5), "action": torch.randn(50, 1)}, batch_size=[50])
    bt = BradleyTerryLoss(model)
    out = anchor_refit.AnchoredLoss(bt, prior, 0.0, 3.0, torch.Generator().manual_seed(7))(_labels())
    rows = prior[torch.randint(50, (anchor_refit.ANCHOR_BATCH,), generator=torch.Generator().manual_seed(7))]
    with torch.no_grad():
        by_hand = 3.0 * model.member_rewards(rows["observation"], rows["action"]).pow(2).mean()
    torch.testing.assert_close(out["loss_anchor"].detach(), by_hand)
    torch.testing.assert_close(out["loss_reward"], bt(_labels())["loss_reward"])
    plain = anchor_refit.AnchoredLoss(bt, prior, 0.0, 0.0, torch.Generator())(_labels())
    assert "loss_anchor" not in plain.keys()


@pytest.fixture
def sdp_run(run):  # noqa: F811 (the reward-coverage fixture, made an SDP run with its settings)
    run_dir, model, rows = run
    config = {"sdp": True, "seed": 0, "resolved_feedback": {
        "reward_model": {"num_members": 2, "hidden_sizes": [8], "feedback_activation": "tanh",
                         "lr": 1e-2, "batch_size": 8, "max_epochs": 30, "stop_accuracy": 2.0},
        "sdp": {"pretrain_form": "per_transition", "pretrain_activation": "tanh",
                "pretrain_max_epochs": 5},
        "queries": {"segment_length": 4}}}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    return run_dir, rows[:10]


def test_a_heavier_anchor_holds_the_prior_rows_nearer_r_min(sdp_run):
    run_dir, prior = sdp_run

    def prior_mean_square(weight):
        model = anchor_refit.replay(run_dir, weight)
        with torch.no_grad():
            return float(model.member_rewards(prior["observation"], prior["action"]).pow(2).mean())

    # The one label prefers a 40 rad/s hanging segment: unanchored, the reward climbs with
    # speed over the prior rows (1-10 rad/s) too.
    assert prior_mean_square(100.0) < 0.5 * prior_mean_square(0.0)
    text = "\n".join(anchor_refit.report(run_dir, [0.0]))
    assert "| the run's final model |" in text and "| replayed, anchor weight 0 |" in text
    assert "10 prior rows at r_min" in text


def test_runs_it_cannot_replay_are_refused_by_name(sdp_run):
    run_dir, _ = sdp_run
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    (run_dir / "config.yaml").write_text(yaml.safe_dump({**config, "sdp": False}))
    with pytest.raises(SystemExit, match="not an SDP run"):
        anchor_refit.report(run_dir, [0.0])
    (run_dir / "checkpoint" / "state.pt").unlink()
    with pytest.raises(SystemExit, match="checkpoint/state.pt missing"):
        anchor_refit.report(run_dir, [0.0])
    with pytest.raises(SystemExit):
        anchor_refit.main([str(run_dir), "--weights", "-1"])


def test_the_standardised_replay_standardises_by_the_prior_rows(sdp_run):
    run_dir, prior = sdp_run
    model = anchor_refit.replay(run_dir, 0.0, standardize=True)
    x = torch.cat([prior["observation"], prior["action"]], -1)
    torch.testing.assert_close(model.input_loc, x.mean(0))
    assert not anchor_refit.replay(run_dir, 0.0)._standardize
    text = "\n".join(anchor_refit.report(run_dir, [0.0], standardize=True))
    assert "| replayed, inputs standardised, anchor weight 0 |" in text


def test_the_bounded_replays_clamp_or_standardise_by_every_row(sdp_run):
    run_dir, prior = sdp_run
    rows = reward_coverage._rows(run_dir)
    every = anchor_refit.replay(run_dir, 0.0, True, stats_of_every_row=True)
    x = torch.cat([rows["observation"], rows["action"]], -1)
    torch.testing.assert_close(every.input_loc, x.mean(0))
    clamped = anchor_refit.replay(run_dir, 0.0, True, clamp=True)
    z = clamped._input(prior["observation"] * 1e3, prior["action"])
    assert z.abs().max() == anchor_refit.CLIP  # far rows read as ones at the bound
    # Beyond the bound the reward is flat: a state 10x farther out reads the same.
    far = prior["observation"].sign() * 1e3
    torch.testing.assert_close(clamped.member_rewards(far, prior["action"]),
                               clamped.member_rewards(far * 10, prior["action"]))
    with pytest.raises(ValueError, match="pass standardize"):
        anchor_refit.replay(run_dir, 0.0, clamp=True)
    text = "\n".join(anchor_refit.report(run_dir, [0.0], input_bounds=True))
    assert f"clamped to ±{anchor_refit.CLIP:g}, anchor weight 0 |" in text
    assert "standardised by every row of the final buffer, anchor weight 0 |" in text
