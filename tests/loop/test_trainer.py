"""The trainer's external prior-data seam (the transfer experiment's D_sub)."""

from __future__ import annotations

import pytest
import torch

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.data import PRIOR_KEY, DatasetMismatchError, collect_suboptimal
from sdp_torchrl.data._suboptimal import TRAJ_KEY
from sdp_torchrl.loop import FeedbackConfig, HumanInTheLoopTrainer
from sdp_torchrl.training import RunLogger

SAC = SACConfig(hidden_sizes=(16, 16), batch_size=16)


def _trainer(tmp_path, env_id, prior_data, sdp=True):
    fb = FeedbackConfig(sdp=sdp, budget=4, random_steps=500, unsup_steps=0,
                        hidden_sizes=(16,), num_members=1)
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    return HumanInTheLoopTrainer(env_id, SAC, fb, tmp_path, logger, total_steps=1_000,
                                 eval_every=10_000, progress=False, prior_data=prior_data)


@pytest.fixture(scope="module")
def stand_data():
    return collect_suboptimal("dmc:walker-stand", 300, seed=1, progress=False)


@pytest.mark.parametrize("sdp", [True, False])
def test_prior_data_replaces_the_random_steps(tmp_path, stand_data, sdp):
    trainer = _trainer(tmp_path, "dmc:walker-walk", stand_data, sdp=sdp)
    trainer.collect_random()
    # 300 prior transitions, not the config's 500 random steps.
    assert trainer.step == 300 and len(trainer.buffer) == 300
    stored = trainer.buffer.storage._storage[:300]
    assert stored.get(PRIOR_KEY).all()
    assert torch.equal(stored.get("observation"), stand_data.data.get("observation"))
    assert torch.equal(stored.get("action"), stand_data.data.get("action"))
    assert (stored.get(("next", "learned_reward")) == trainer.r_min).all()
    assert torch.equal(stored.get(TRAJ_KEY), stand_data.data.get(TRAJ_KEY))
    # Their true reward is walker-stand's: a scripted teacher must never see them.
    assert len(trainer.pool) == 0
    # Online batches still fit the same storage afterwards, with fresh trajectory ids.
    trainer.cfg = trainer.cfg.override(unsup_steps=50)
    trainer.explore_unsupervised()
    online = trainer.buffer.storage._storage[300:350]
    assert len(trainer.buffer) == 350
    # Exploration joins D_sub only in SDP runs (unsup_as_suboptimal).
    assert (online.get(PRIOR_KEY) == sdp).all() and len(trainer.pool) == (0 if sdp else 50)
    assert online.get(TRAJ_KEY).min() > stand_data.data.get(TRAJ_KEY).max()


def test_sdp_pretrains_on_the_prior_data(tmp_path, stand_data):
    trainer = _trainer(tmp_path, "dmc:walker-walk", stand_data)
    trainer.collect_random()
    trainer.cfg = trainer.cfg.override(pretrain_max_epochs=1, agent_update_steps=20,
                                       reset_updates=1)
    trainer.run_sdp_phases()
    assert trainer.step == 320


def test_another_robots_data_is_rejected_before_training(tmp_path):
    cheetah = collect_suboptimal("dmc:cheetah-run", 50, progress=False)
    with pytest.raises(DatasetMismatchError, match=r"robot cheetah.*robot walker.*same robot"):
        _trainer(tmp_path, "dmc:walker-walk", cheetah)
