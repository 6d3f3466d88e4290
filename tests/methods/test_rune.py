"""RUNE: the β_t schedule, the bonus on sampled batches, and that only agent batches change."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods import RUNEConfig, RUNETrainer, add_rune_bonus, rune_beta
from sdp_torchrl.training import RunLogger


def test_beta_schedule_is_exponential_not_linear():
    cfg = RUNEConfig()
    assert rune_beta(0, cfg) == pytest.approx(0.05)
    # 0.05 * (1 - 1e-5) ** 100_000 = 0.05 * exp(100_000 * log(1 - 1e-5))
    assert rune_beta(100_000, cfg) == pytest.approx(0.05 * math.exp(1e5 * math.log1p(-1e-5)))
    assert rune_beta(100_000, cfg) == pytest.approx(0.018394, abs=1e-6)
    # Read literally as linear, the table's schedule would be 0 here; this one is not.
    assert rune_beta(5_000, cfg) > 0.047
    assert rune_beta(10, RUNEConfig(beta_init=1.0, beta_decay=0.5)) == pytest.approx(0.5 ** 10)


def test_bonus_adds_beta_times_std():
    sample = TensorDict({"next": TensorDict({
        "learned_reward": torch.tensor([[0.5], [-1.0]]),
        "learned_reward_std": torch.tensor([[0.2], [0.0]])}, [2])}, [2])
    add_rune_bonus(sample, 0.1)
    torch.testing.assert_close(sample["next", "learned_reward"], torch.tensor([[0.52], [-1.0]]))
    torch.testing.assert_close(sample["next", "learned_reward_mean"], torch.tensor([[0.5], [-1.0]]))


def test_unknown_option_is_a_clear_error():
    with pytest.raises(ValueError, match="beta"):
        RUNEConfig().override(bta_init=1.0)


def test_trainer_updates_on_augmented_copies_only(tmp_path):
    sac = sac_preset("dmc:cartpole-swingup", "preference", "cpu").override(
        hidden_sizes=(16, 16), batch_size=8)
    fb = feedback_preset("dmc:cartpole-swingup", "preference", scale="cpu").override(
        reward_model={"hidden_sizes": (8,)}, schedule={"random_steps": 50, "unsup_steps": 0, "learning_steps": 10})
    trainer = RUNETrainer.build("dmc:cartpole-swingup", sac, fb, tmp_path,
                                RunLogger(tmp_path, {}, wandb_mode="disabled"),
                                method_cfg=RUNEConfig(beta_init=0.5, beta_decay=0.0),
                                progress=False)
    trainer.collect_random()
    storage = trainer.buffer.storage._storage
    n = len(trainer.buffer)
    storage.get(("next", "learned_reward"))[:n] = 1.0
    storage.get(("next", "learned_reward_std"))[:n] = 0.4
    seen = []
    trainer.agent.update = lambda batch: seen.append(batch) or batch
    trainer.agent_step(trainer.buffer.sample())
    # The critic sees 1 + 0.5 * 0.4; the buffer keeps 1.
    torch.testing.assert_close(seen[0]["next", "learned_reward"],
                               torch.full((8, 1), 1.2))
    assert bool((storage.get(("next", "learned_reward"))[:n] == 1.0).all())
