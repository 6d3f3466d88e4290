"""A trainer built from parts: ``build_parts`` builds and touches the disk, the constructor
only stores what it is given."""

from __future__ import annotations

import builtins
import os
import shutil
from pathlib import Path

import pytest

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.loop import (
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    build_parts,
)
from sdp_torchrl.methods import DeepTAMERTrainer, MRNTrainer, RUNETrainer, SURFTrainer
from sdp_torchrl.training import RunLogger

SAC = SACConfig(hidden_sizes=(16, 16), batch_size=16)
FB = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                    queries=QueryConfig(budget=4, segment_length=60),
                    schedule=ScheduleConfig(random_steps=200, unsup_steps=0, learning_steps=200))


def _tree(root: Path) -> list[tuple[str, int]]:
    return sorted((str(p.relative_to(root)), p.stat().st_mtime_ns) for p in root.rglob("*"))


def _refuse(*args, **kwargs):
    raise AssertionError("the trainer's constructor touched the disk")


class _NoSeams(HumanInTheLoopTrainer):
    """Every seam fails: the constructor must call none."""

    def agent_step(self, sample):
        raise AssertionError("agent_step called")

    def after_env_steps(self, batch):
        raise AssertionError("after_env_steps called")

    def after_answers(self, queries, answers):
        raise AssertionError("after_answers called")

    def extra_state(self):
        raise AssertionError("extra_state called")

    def load_extra_state(self, state):
        raise AssertionError("load_extra_state called")


@pytest.mark.parametrize("cls", [_NoSeams, RUNETrainer, MRNTrainer, SURFTrainer])
def test_a_trainer_built_from_parts_touches_no_disk_and_calls_no_seam(tmp_path, monkeypatch,
                                                                       cls):
    parts = build_parts("dmc:pendulum-swingup", SAC, FB, tmp_path / "built")
    if cls is SURFTrainer:
        parts = SURFTrainer.build("dmc:pendulum-swingup", SAC, FB, tmp_path / "built",
                                  RunLogger(tmp_path, {}, wandb_mode="disabled")).parts
    logger = RunLogger(tmp_path / "logs", {}, wandb_mode="disabled")
    before = _tree(tmp_path)
    for owner, name in [(builtins, "open"), (os, "open"), (os, "mkdir"), (os, "makedirs"),
                        (os, "remove"), (os, "unlink"), (os, "rename"), (os, "replace"),
                        (shutil, "rmtree"), (Path, "mkdir"), (Path, "touch"),
                        (Path, "write_text"), (Path, "write_bytes"), (Path, "unlink")]:
        monkeypatch.setattr(owner, name, _refuse)
    trainer = cls(parts, SAC, FB, tmp_path / "elsewhere", logger, progress=False)
    monkeypatch.undo()
    assert _tree(tmp_path) == before and not (tmp_path / "elsewhere").exists()
    assert trainer.buffer is parts.buffer and trainer.store is parts.store
    assert trainer.agent is parts.agent and trainer.teacher is parts.teacher
    assert trainer.total_steps == 400 and trainer.phase == "start"


def test_build_parts_makes_the_scratch_buffer_and_the_store_and_one_part_can_be_swapped(
        tmp_path):
    (tmp_path / "buffer_storage").mkdir()
    (tmp_path / "buffer_storage" / "stale").write_text("left by a crashed process")
    parts = build_parts("dmc:pendulum-swingup", SAC, FB, tmp_path)
    assert not (tmp_path / "buffer_storage" / "stale").exists()
    assert (tmp_path / "feedback").is_dir() and parts.buffer.storage.max_size == 400
    other = build_parts("dmc:pendulum-swingup", SAC, FB, tmp_path / "other")
    swapped = parts.replace(teacher=other.teacher)
    trainer = HumanInTheLoopTrainer(swapped, SAC, FB, tmp_path, RunLogger(
        tmp_path, {}, wandb_mode="disabled"))
    assert trainer.teacher is other.teacher and trainer.buffer is parts.buffer


def test_a_method_hands_in_its_own_parts(tmp_path):
    from sdp_torchrl.agents import SACAgent
    from sdp_torchrl.envs import make_env
    from sdp_torchrl.methods import GreedyRewardAgent, QValueTeacher, SURFLoss

    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    surf = SURFTrainer.build("dmc:pendulum-swingup", SAC, FB, tmp_path / "surf", logger)
    assert isinstance(surf.reward_loss, SURFLoss)
    scalar = FB.override(queries={"kind": "scalar", "segment_length": 1})
    env = make_env("dmc:pendulum-swingup")
    teacher = QValueTeacher(SACAgent(SAC, 3, env.action_spec))
    tamer = DeepTAMERTrainer.build("dmc:pendulum-swingup", SAC, scalar, tmp_path / "tamer",
                                   logger, teacher=teacher)
    assert isinstance(tamer.agent, GreedyRewardAgent)
    assert tamer.agent.reward_model is tamer.reward_model
    with pytest.raises(TypeError, match="SURFLoss"):
        SURFTrainer(build_parts("dmc:pendulum-swingup", SAC, FB, tmp_path / "plain"), SAC, FB, tmp_path, logger)
