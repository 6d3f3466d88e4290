"""The speed record of a run's summary, and the warning of a study started on busy cores."""

from __future__ import annotations

import pytest

from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.training import busy_warning, phase_steps, speed_record


def test_phase_steps_add_up_to_the_run_for_every_arm():
    sdp = feedback_preset("dmc:cartpole-swingup", sdp=True, scale="cpu")
    base = feedback_preset("dmc:cartpole-swingup", scale="cpu")
    online = base.override(queries={"baseline_pool": "online"})
    walker = feedback_preset("dmc:walker-walk", scale="cpu")  # with an exploration phase
    assert phase_steps(sdp.to_dict(), 150_000, 1000) == {
        "random": 50_000, "agent_update": 5000, "feedback_phase": 95_000}
    assert phase_steps(base.to_dict(), 150_000, 1000) == {"random": 50_000,
                                                           "feedback_phase": 100_000}
    assert phase_steps(online.to_dict(), 150_000, 1000) == {
        "random": 50_000, "first_episode": 1000, "feedback_phase": 99_000}
    for warm in (base, online):  # the warm-up fills the online pool: no first episode
        assert phase_steps(warm.override(schedule={"warmup_steps": 5000}).to_dict(), 150_000,
                           1000) == {"random": 50_000, "warmup": 5000, "feedback_phase": 95_000}
    assert phase_steps(walker.to_dict(), 152_000, 1000) == {
        "random": 50_000, "unsup": 2000, "feedback_phase": 100_000}


def test_the_speed_record_divides_each_timed_phase_and_keeps_the_load():
    rec = speed_record({"random": 10.0, "feedback_phase": 400.0, "eval": 3.0},
                       {"random": 5000, "feedback_phase": 20_000, "agent_update": 100},
                       load_start=0.31, load_end=2.456)
    assert rec["env_steps_per_s"] == {"random": 500.0, "feedback_phase": 50.0}
    assert (rec["load_start"], rec["load_end"]) == (0.31, 2.46)


@pytest.mark.parametrize(("load", "jobs", "cores", "slower"), [
    (2.0, 2, 2, "2.0x"), (1.0, 1, 2, None), (0.3, 2, 2, None), (3.0, 1, 4, None),
    (6.0, 2, 4, "2.0x")])
def test_a_study_on_busy_cores_is_warned_how_much_slower_it_runs(load, jobs, cores, slower):
    text = busy_warning(load, jobs, cores=cores)
    if slower is None:
        assert text is None
    else:
        assert f"about {slower} slower" in text and "--jobs" in text
