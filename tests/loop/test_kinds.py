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


def test_the_trainer_runs_on_what_the_entry_holds_and_has_no_if_on_the_kind(tmp_path,
                                                                            monkeypatch):
    """An entry is data: a run whose entry holds other callables runs those, so a new kind
    is one entry (and its ``Literal``). Neither the trainer nor the kinds test a name."""
    import dataclasses
    import inspect
    import re

    from sdp_torchrl.agents import SACConfig
    from sdp_torchrl.loop import (
        FEEDBACK_KINDS,
        FeedbackConfig,
        HumanInTheLoopTrainer,
        QueryConfig,
        RewardModelConfig,
        ScheduleConfig,
        _kinds,
        _trainer,
    )
    from sdp_torchrl.training import RunLogger

    calls = []
    scalar = FEEDBACK_KINDS["scalar"]

    def spy(name, fn):
        def wrapped(*args, **kwargs):
            calls.append(name)
            return fn(*args, **kwargs)
        return wrapped

    monkeypatch.setitem(FEEDBACK_KINDS, "scalar", dataclasses.replace(
        scalar, reward_loss=spy("loss", scalar.reward_loss),
        default_teacher=spy("teacher", scalar.default_teacher),
        draw_queries=spy("draw", scalar.draw_queries)))
    fb = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(8,), num_members=1,
                                                       max_epochs=1),
                        queries=QueryConfig(kind="scalar", budget=2, per_session=2,
                                            segment_length=5, pool_episodes=1),
                        schedule=ScheduleConfig(random_steps=100, unsup_steps=0,
                                                learning_steps=100, feedback_frequency=100))
    trainer = HumanInTheLoopTrainer.build(
        "dmc:pendulum-swingup", SACConfig(hidden_sizes=(8,), batch_size=8), fb, tmp_path,
        RunLogger(tmp_path, {}, wandb_mode="disabled"), eval_every=10_000, eval_episodes=1,
        progress=False)
    trainer.train()
    assert calls == ["teacher", "loss", "draw"] and trainer.store.num_labels() == 2
    for module in (_kinds, _trainer):  # no comparison of a kind's name, no is_preference
        source = inspect.getsource(module)
        assert not re.search(r"(name|kind)\s*[!=]=|is_preference", source), module.__name__
