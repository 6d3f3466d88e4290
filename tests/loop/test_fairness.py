"""The fairness table: each phase's transitions land where ``FAIRNESS`` says, in both arms
and under the two ablations that move them."""

from __future__ import annotations

import pytest

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.data import PRIOR_KEY, TRAJ_KEY
from sdp_torchrl.loop import (
    ARMS,
    FAIRNESS,
    PHASES,
    Destination,
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
    destination,
)
from sdp_torchrl.training import RunLogger, phase_steps

RANDOM, EXPLORATION, AGENT_UPDATE, LEARNING = 200, 100, 200, 400


def test_the_table_covers_every_phase_of_every_arm_but_each_arms_own_learning_phase():
    assert {(p, a) for p in PHASES for a in ARMS} ^ set(FAIRNESS) == {
        ("agent_update", "baseline"), ("agent_update", "baseline_online"), ("warmup", "sdp")}
    with pytest.raises(ValueError, match="only SDP runs it"):
        destination("agent_update", sdp=False)
    with pytest.raises(ValueError, match="only the baselines run it"):
        destination("warmup", sdp=True)
    with pytest.raises(ValueError, match="Unknown phase"):
        destination("warm_start", sdp=True)
    with pytest.raises(ValueError, match="Unknown baseline_pool"):
        destination("random", sdp=False, baseline_pool="none")


def test_the_online_pool_variant_keeps_the_baselines_seed_steps_from_its_teacher_only():
    for phase in ("random", "exploration"):
        assert destination(phase, sdp=False, baseline_pool="online") == Destination(
            query_pool=False, prior=False)  # still in the agent buffer, never r_min
    assert destination("feedback", sdp=False, baseline_pool="online") == Destination(True, False)
    assert destination("warmup", sdp=False, baseline_pool="online") == Destination(True, False)
    # SDP's pool never held them: the variant leaves SDP as it is.
    for phase in ("random", "exploration", "agent_update", "feedback"):
        assert destination(phase, sdp=True, baseline_pool="online") == destination(
            phase, sdp=True)


def test_sdp_keeps_its_random_steps_from_the_teacher_and_the_baseline_does_not():
    assert destination("random", sdp=True) == Destination(query_pool=False, prior=True)
    assert destination("random", sdp=False) == Destination(query_pool=True, prior=False)
    assert destination("exploration", sdp=True) == Destination(query_pool=False, prior=True)
    assert destination("exploration", sdp=True, exploration_as_suboptimal=False) == Destination(
        query_pool=True, prior=False)
    # Without the agent update phase nothing else would fill SDP's pool before a session.
    assert destination("random", sdp=True, agent_update_phase=False) == Destination(True, True)
    # Another task's data is never rated, in either arm.
    for sdp in (True, False):
        assert destination("prior_data", sdp=sdp, agent_update_phase=False) == Destination(
            False, True)


def _phases(cfg: FeedbackConfig) -> list[tuple[str, int]]:
    phases = [("random", RANDOM), ("exploration", EXPLORATION)]
    if cfg.sdp.enabled and cfg.sdp.agent_update:
        return [*phases, ("agent_update", AGENT_UPDATE), ("feedback", LEARNING - AGENT_UPDATE)]
    if cfg.schedule.warmup_steps:
        return [*phases, ("warmup", AGENT_UPDATE), ("feedback", LEARNING - AGENT_UPDATE)]
    return [*phases, ("feedback", LEARNING)]


@pytest.mark.parametrize(("arm", "baseline_pool", "warmup"), [
    ({"enabled": True}, "paper", 0), ({"enabled": False}, "paper", 0),
    ({"enabled": True, "agent_update": False}, "paper", 0),
    ({"enabled": True, "unsup_as_suboptimal": False}, "paper", 0),
    ({"enabled": False}, "online", 0), ({"enabled": False}, "paper", AGENT_UPDATE),
    ({"enabled": False}, "online", AGENT_UPDATE)],
    ids=["sdp", "baseline", "sdp-no-agent-update", "sdp-exploration-online", "baseline-online",
         "baseline-warmup", "baseline-online-warmup"])
def test_each_phases_transitions_land_where_the_table_says(arm, baseline_pool, warmup,
                                                           tmp_path):
    sac = SACConfig(hidden_sizes=(16, 16), batch_size=16, frames_per_batch=100)
    fb = FeedbackConfig(
        sdp=SDPConfig(pretrain_max_epochs=1, **arm),
        reward_model=RewardModelConfig(max_epochs=1, hidden_sizes=(16,), num_members=1),
        queries=QueryConfig(budget=4, per_session=2, segment_length=10, pool_episodes=1,
                            baseline_pool=baseline_pool),
        schedule=ScheduleConfig(random_steps=RANDOM, unsup_steps=EXPLORATION,
                                learning_steps=LEARNING, feedback_frequency=AGENT_UPDATE,
                                reset_updates=2, warmup_steps=warmup))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", sac, fb, tmp_path, logger,
                                          eval_every=10_000, eval_episodes=1, progress=False)
    trainer.train()
    # The phase before the first session ran, and no other one.
    first_episode = not fb.sdp.enabled and baseline_pool == "online" and not warmup
    assert ("warmup" in trainer.timings) == bool(warmup)
    assert ("first_episode" in trainer.timings) == first_episode
    # The run-speed record counts the same phases (it reads a finished run's config).
    counted = phase_steps(fb.to_dict(), trainer.total_steps, trainer.task.episode_length)
    timed = {"random", "unsup", "agent_update", "warmup", "first_episode"} & set(trainer.timings)
    assert set(counted) - {"feedback_phase"} == timed
    rows = trainer.buffer.rows()
    pool_ids = set(trainer.pool._buffer.storage[:len(trainer.pool)].get(TRAJ_KEY).tolist())
    assert len(rows) == RANDOM + EXPLORATION + LEARNING  # every transition in the buffer
    start = 0
    for phase, n in _phases(fb):
        part = rows[start:start + n]
        start += n
        want = destination(phase, sdp=fb.sdp.enabled, agent_update_phase=fb.sdp.agent_update,
                           exploration_as_suboptimal=fb.sdp.unsup_as_suboptimal,
                           baseline_pool=baseline_pool)
        prior = part.get(PRIOR_KEY).reshape(-1)
        assert bool(prior.all()) == want.prior and bool(prior.any()) == want.prior, phase
        ids = set(part.get(TRAJ_KEY).tolist())
        assert (ids <= pool_ids if want.query_pool else not ids & pool_ids), phase
