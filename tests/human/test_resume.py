"""A run stopped during its first feedback session resumes, asking only what is unanswered."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.human import HumanTeacher, SessionAborted
from sdp_torchrl.loop import (
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
)
from sdp_torchrl.training import RunLogger
from tests.human.conftest import ENV_ID, TINY, Participant

SAC = SACConfig(hidden_sizes=(16, 16), batch_size=16)
# Two sessions of two queries: the first after exploration (and SDP's agent update phase),
# the second 100 env steps later.
FB = FeedbackConfig(sdp=SDPConfig(pretrain_max_epochs=1),
                    reward_model=RewardModelConfig(max_epochs=2, hidden_sizes=(16,), num_members=1),
                    queries=QueryConfig(budget=4, per_session=2, segment_length=5, pool_episodes=1),
                    schedule=ScheduleConfig(random_steps=100, unsup_steps=50, learning_steps=150,
                                            agent_update_steps=50, feedback_frequency=100,
                                            reset_updates=2))


def trainer(run_dir, sdp: bool) -> tuple[HumanInTheLoopTrainer, HumanTeacher]:
    teacher = HumanTeacher(run_dir / "human", ENV_ID, TINY.override(practice_pairs=0))
    logger = RunLogger(run_dir, {}, wandb_mode="disabled")
    return HumanInTheLoopTrainer.build(ENV_ID, SAC, FB.override(sdp={"enabled": sdp}), run_dir, logger,
                                       teacher=teacher, eval_every=10_000,
                                       eval_episodes=1, progress=False), teacher


def run_to_the_end(trainer, teacher) -> tuple[dict, list[list[int]]]:
    """The restarted run, with a participant answering "second" to everything: its summary
    and the query ids shown in each session."""
    person = Participant(teacher, "second")
    try:
        summary = trainer.train()
    finally:
        person.stop()
        teacher.close()
    return summary, person.shown


@pytest.mark.parametrize("sdp", [True, False])
def test_a_crash_in_the_first_session_resumes_and_loses_or_repeats_no_label(tmp_path, sdp):
    first, teacher = trainer(tmp_path, sdp)
    person = Participant(teacher, "first", stop_after=1)
    with pytest.raises(SessionAborted, match="1 of 2 queries unanswered"):
        first.train()
    person.stop()
    teacher.close()
    assert person.shown == [[0, 1]]
    # The restart: only query 1 is asked again, then the run goes on to its second session.
    summary, shown = run_to_the_end(*trainer(tmp_path, sdp))
    assert shown == [[1], [2, 3]]
    assert summary["steps"] == 300 and summary["labels"] == 4 and summary["sessions"] == 2
    with FeedbackStore(tmp_path / "feedback") as store:
        answers = store.answers()
        assert store.num_queries == 4 and store.pending() == []
        assert sorted(Counter(r["query_id"] for r in answers).items()) == [
            (0, 1), (1, 1), (2, 1), (3, 1)]
        # The answer given before the crash is the one kept: "first" is label 0.
        assert {r["query_id"]: r["label"] for r in answers} == {0: 0.0, 1: 1.0, 2: 1.0, 3: 1.0}
        assert [s["session"] for s in store.sessions()] == [1, 2]


def test_a_crash_in_the_second_session_counts_every_session_once(tmp_path):
    """Killed one answer into session 2: the resumed run holds session 2 (asking only its
    unanswered query), then session 3. The store, the teacher's ``sessions.jsonl`` and the
    run's summary (what ``summary.json`` stores) all count three sessions of two queries."""
    fb = FB.override(queries={"budget": 6}, schedule={"learning_steps": 250})

    def make(run_dir):
        teacher = HumanTeacher(run_dir / "human", ENV_ID, TINY.override(practice_pairs=0))
        logger = RunLogger(run_dir, {}, wandb_mode="disabled")
        return HumanInTheLoopTrainer.build(
            ENV_ID, SAC, fb.override(sdp={"enabled": True}), run_dir, logger, teacher=teacher,
            eval_every=10_000, eval_episodes=1, progress=False), teacher

    first, teacher = make(tmp_path)
    person = Participant(teacher, "first", stop_after=3)
    with pytest.raises(SessionAborted, match="session 2 stopped with 1 of 2"):
        first.train()
    person.stop()
    teacher.close()
    assert person.shown == [[0, 1], [2, 3]]
    summary, shown = run_to_the_end(*make(tmp_path))
    assert shown == [[3], [4, 5]]
    assert summary["sessions"] == 3 and summary["labels"] == 6 and summary["steps"] == 400
    with FeedbackStore(tmp_path / "feedback") as store:
        assert [(s["session"], s["num_queries"], s["num_labels"]) for s in store.sessions()] == [
            (1, 2, 2), (2, 2, 2), (3, 2, 2)]
    lines = [json.loads(line) for line in
             (tmp_path / "human" / "sessions.jsonl").read_text().splitlines()]
    assert [(s["session"], s["queries"], s["asked"]) for s in lines] == [
        (1, 2, 2), (2, 2, 1), (3, 2, 2)]
    # The schedule kept its steps: session 3 came a feedback period after session 2 was
    # asked (step 300), not a period after the checkpoint it resumed from (step 200).
    assert [s["env_step"] for s in FeedbackStore(tmp_path / "feedback").sessions()] == [
        200, 300, 400]
