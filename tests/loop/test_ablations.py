"""The SDP ablation switches of FeedbackConfig: each changes exactly what it should."""

from __future__ import annotations

import pytest
import torch

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.data import PRIOR_KEY, fake_transitions
from sdp_torchrl.loop import (
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
)
from sdp_torchrl.loop import _trainer as trainer_module
from sdp_torchrl.training import RunLogger

SAC = SACConfig(hidden_sizes=(16, 16), batch_size=16)
RANDOM, UPDATE = 300, 100
LEARNED = ("next", "learned_reward")


def _trainer(tmp_path, **switches) -> HumanInTheLoopTrainer:
    """An SDP trainer; ``switches`` are SDPConfig fields."""
    fb = FeedbackConfig(
        sdp=SDPConfig(enabled=True, pretrain_max_epochs=2, **switches),
        reward_model=RewardModelConfig(max_epochs=3, hidden_sizes=(16,), num_members=1),
        queries=QueryConfig(budget=4, per_session=4, segment_length=20),
        schedule=ScheduleConfig(random_steps=RANDOM, unsup_steps=0, learning_steps=2_000 - RANDOM,
                                agent_update_steps=UPDATE, reset_updates=2))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    return HumanInTheLoopTrainer.build("dmc:cartpole-swingup", SAC, fb, tmp_path, logger,
                                       eval_every=100_000, progress=False)


def _rows(trainer):
    stored = trainer.buffer.storage._storage[: len(trainer.buffer)]
    return stored, stored.get(PRIOR_KEY).reshape(-1)


@pytest.fixture
def no_pretraining(monkeypatch):
    """Fails the test if SDP's pre-training runs."""
    def forbidden(*args, **kwargs):
        raise AssertionError("pre-training ran")
    monkeypatch.setattr(trainer_module, "pretrain_reward_model", forbidden)


@pytest.mark.parametrize("changes, match", [
    ({"enabled": False, "pretrain": False}, r"\['sdp.pretrain'\].*act only with sdp.enabled=true"),
    ({"enabled": False, "relabel_prior": False}, "act only with sdp.enabled=true"),
    ({"enabled": True, "pretrain": False, "pretrain_init": "zero"}, "need sdp.pretrain=true"),
    ({"enabled": True, "pretrain": False, "suboptimal_source": "fake"}, "need sdp.pretrain"),
    ({"enabled": True, "pretrain_init": "zero", "suboptimal_source": "fake"}, "reads no data"),
    ({"enabled": True, "pretrain": False, "agent_update": False}, "use sdp.enabled=false"),
    ({"enabled": True, "pretrain_init": "ones"},
     r"sdp.pretrain_init must be one of \['pretrain', 'zero'\], not 'ones'"),
    ({"enabled": True, "suboptimal_source": "expert"},
     r"sdp.suboptimal_source must be one of \['random', 'fake'\], not 'expert'"),
])
def test_combinations_that_make_no_sense_are_rejected(changes, match):
    with pytest.raises(ValueError, match=match):
        FeedbackConfig().override(sdp=changes)


def test_the_defaults_are_the_full_sdp_and_the_yu2022_combination_is_valid():
    sdp = SDPConfig(enabled=True)
    assert (sdp.pretrain, sdp.agent_update, sdp.pretrain_init, sdp.suboptimal_source,
            sdp.relabel_prior) == (True, True, "pretrain", "random", True)
    SDPConfig(enabled=True, pretrain=False, agent_update=False, relabel_prior=False)
    SDPConfig(enabled=False)  # the baseline keeps every default


def _sdp_phases(trainer) -> dict:
    return {**trainer.pretrain_reward(), **trainer.agent_update()}


def _before_feedback(trainer) -> None:
    """Every step of train() before the feedback phase."""
    trainer.collect_random()
    trainer.explore_unsupervised()
    _sdp_phases(trainer)
    trainer.first_feedback_session()


def test_zero_init_leaves_every_output_at_zero_before_feedback(tmp_path):
    trainer = _trainer(tmp_path, pretrain_init="zero")
    trainer.collect_random()
    metrics = _sdp_phases(trainer)
    assert metrics["reward_model/pretrain_zero_init"] == 1.0
    assert all((p == 0).all() for p in trainer.reward_model.parameters())
    stored, _ = _rows(trainer)
    # The agent update phase relabels with the zero model: every row, prior or online, is 0.
    assert len(stored) == RANDOM + UPDATE
    assert (stored.get(LEARNED) == 0).all()
    probe = torch.randn(64, 5), torch.randn(64, 1)
    assert (trainer.reward_model.member_rewards(*probe) == 0).all()


def test_pretraining_is_not_zero_init(tmp_path):
    trainer = _trainer(tmp_path)
    trainer.collect_random()
    _sdp_phases(trainer)
    assert any((p != 0).any() for p in trainer.reward_model.parameters())


def test_fake_source_pretrains_on_normal_inputs_and_keeps_the_true_data(tmp_path, monkeypatch):
    trainer = _trainer(tmp_path, suboptimal_source="fake")
    trainer.collect_random()
    seen = {}

    def capture(model, data, r_min, **kwargs):
        seen["data"] = data
        return {}
    monkeypatch.setattr(trainer_module, "pretrain_reward_model", capture)
    before, prior = _rows(trainer)
    real_obs = before.get("observation").clone()
    _sdp_phases(trainer)
    data = seen["data"]
    # As many fake rows as prior rows, drawn as fake_transitions draws them: N(0, 1).
    expected = fake_transitions(trainer.env, int(prior.sum()), seed=trainer.seed).data
    assert data.batch_size[0] == RANDOM
    assert torch.equal(data.get("observation"), expected.get("observation"))
    assert torch.equal(data.get("action"), expected.get("action"))
    obs = data.get("observation")
    assert abs(obs.mean().item()) < 0.1 and abs(obs.std().item() - 1) < 0.1
    assert not torch.equal(obs, real_obs)
    # The agent buffer keeps the true random transitions.
    after, _ = _rows(trainer)
    assert torch.equal(after.get("observation")[:RANDOM], real_obs)


def test_fake_segment_sum_pretraining_runs(tmp_path):
    trainer = _trainer(tmp_path, suboptimal_source="fake", pretrain_form="segment_sum",
                       agent_update=False)
    trainer.collect_random()
    assert _sdp_phases(trainer)["reward_model/pretrain_epochs"] >= 1


@pytest.mark.parametrize("relabel_prior", [True, False])
def test_relabel_prior_false_keeps_prior_rows_at_r_min_after_a_session(tmp_path, relabel_prior):
    trainer = _trainer(tmp_path, relabel_prior=relabel_prior)
    _before_feedback(trainer)
    assert trainer.store.num_labels() == 4
    stored, prior = _rows(trainer)
    prior_rewards, online = stored.get(LEARNED)[prior], stored.get(LEARNED)[~prior]
    assert not (online == trainer.r_min).all()
    if relabel_prior:
        assert torch.allclose(prior_rewards.reshape(-1), _predict(trainer, stored[prior]))
        assert not (prior_rewards == trainer.r_min).all()
    else:
        assert (prior_rewards == trainer.r_min).all()
        assert torch.allclose(online.reshape(-1), _predict(trainer, stored[~prior]))


@torch.no_grad()
def _predict(trainer, rows) -> torch.Tensor:
    return trainer.reward_model.member_rewards(rows.get("observation"),
                                               rows.get("action")).mean(-1)


def test_pretrain_only_skips_the_agent_update_and_puts_the_data_in_the_pool(tmp_path):
    trainer = _trainer(tmp_path, agent_update=False)
    _before_feedback(trainer)
    # No agent-update steps; the first session asked about the random data themselves.
    assert trainer.step == RANDOM and len(trainer.buffer) == RANDOM
    assert len(trainer.pool) == RANDOM
    assert trainer.store.num_labels() == 4
    assert _rows(trainer)[1].all()


def test_pretrain_only_runs_pretraining(tmp_path):
    trainer = _trainer(tmp_path, agent_update=False)
    trainer.collect_random()
    assert "reward_model/pretrain_epochs" in _sdp_phases(trainer)


def test_agent_update_only_keeps_the_random_model_and_prior_rows_at_r_min(tmp_path,
                                                                        no_pretraining):
    trainer = _trainer(tmp_path, pretrain=False)
    trainer.collect_random()
    initial = [p.clone() for p in trainer.reward_model.parameters()]
    _sdp_phases(trainer)
    assert all(torch.equal(a, b) for a, b in zip(initial, trainer.reward_model.parameters(), strict=True))
    stored, prior = _rows(trainer)
    assert trainer.step == RANDOM + UPDATE and int(prior.sum()) == RANDOM
    assert (stored.get(LEARNED)[prior] == trainer.r_min).all()
    # Only the agent-update transitions feed the query pool.
    assert len(trainer.pool) == UPDATE


def test_yu2022_is_pebble_with_frozen_r_min_prior_data(tmp_path, no_pretraining):
    trainer = _trainer(tmp_path, pretrain=False, agent_update=False,
                       relabel_prior=False)
    _before_feedback(trainer)
    stored, prior = _rows(trainer)
    assert trainer.step == RANDOM and prior.all() and len(trainer.pool) == RANDOM
    assert trainer.store.num_labels() == 4
    assert (stored.get(LEARNED) == trainer.r_min).all()
