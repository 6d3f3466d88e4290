"""The method registry: names, feedback kinds, schedule changes and clear errors."""

from __future__ import annotations

import pytest

from sdp_torchrl.loop import FeedbackConfig, QueryConfig, feedback_preset
from sdp_torchrl.methods import (
    METHODS,
    get_method,
    method_config,
    method_feedback_config,
    method_title,
)


def test_titles():
    assert method_title("pebble", "scalar", False) == "R-PEBBLE"
    assert method_title("pebble", "preference", True) == "SDP + PEBBLE"
    assert method_title("deep_tamer", "scalar", False) == "Deep TAMER"
    assert set(METHODS) == {"pebble", "rune", "surf", "mrn", "deep_tamer"}


def test_unknown_method_and_wrong_feedback_are_clear_errors():
    with pytest.raises(ValueError, match="choose one of"):
        get_method("pebbel")
    with pytest.raises(ValueError, match="feedback=preference"):
        get_method("rune", "scalar")
    with pytest.raises(ValueError, match="feedback=scalar"):
        method_feedback_config("deep_tamer",
                               FeedbackConfig(queries=QueryConfig(kind="preference")))


def test_pebble_has_no_options():
    assert method_config("pebble", "dmc:cartpole-swingup", "cpu") is None
    with pytest.raises(ValueError, match="no method options"):
        method_config("pebble", "dmc:cartpole-swingup", "cpu", {"beta_init": 1.0})


def test_rune_options_override_the_preset():
    cfg = method_config("rune", "dmc:cartpole-swingup", "paper", {"beta_init": 0.1})
    assert (cfg.beta_init, cfg.beta_decay) == (0.1, 1e-5)


def test_pebble_schedule_is_unchanged():
    fb = feedback_preset("dmc:cartpole-swingup", "preference", sdp=True)
    assert method_feedback_config("pebble", fb) == fb
    assert method_feedback_config("rune", fb) == fb


def test_surf_stores_60_step_segments_and_trains_200_epochs():
    fb = method_feedback_config("surf", feedback_preset("dmc:walker-walk", "preference"))
    assert (fb.queries.segment_length, fb.reward_model.max_epochs) == (60, 200)


@pytest.mark.parametrize("env_id, meta_steps", [
    ("dmc:walker-walk", 1000), ("dmc:quadruped-walk", 3000), ("metaworld:door-open", 10000),
    ("dmc:cheetah-run", 5000), ("dmc:cartpole-swingup", 5000)])
def test_mrn_meta_steps_follow_the_table(env_id, meta_steps):
    assert method_config("mrn", env_id, "paper").meta_steps == meta_steps


def test_deep_tamer_feedback_is_per_state_action():
    fb = feedback_preset("dmc:cartpole-swingup", "scalar", scale="cpu")
    tamer = method_feedback_config("deep_tamer", fb)
    assert tamer.queries.segment_length == 1 and tamer.schedule.unsup_steps == 0
    assert tamer.queries.budget == 50 * fb.queries.budget
    cfg = method_config("deep_tamer", "dmc:cartpole-swingup", "cpu", {"segment_size": 10})
    assert method_feedback_config("deep_tamer", fb, cfg).queries.budget == 10 * fb.queries.budget
