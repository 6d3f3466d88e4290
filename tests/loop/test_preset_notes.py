"""A preset's note states the numbers of the fields beside it, for every preset the code
can build and after any override of those fields: a note built once from the preset's
values said "200k learning steps, feedback every 10000" in runs whose fields said 100k and
5000."""

from __future__ import annotations

import itertools
import re

import pytest

from sdp_torchrl import sac_preset
from sdp_torchrl.envs import TASKS
from sdp_torchrl.loop import feedback_preset


def _buildable():
    """Every (env_id, feedback, sdp, scale, human, transfer) that feedback_preset accepts."""
    for env_id, feedback, sdp, scale, human, transfer in itertools.product(
            sorted(TASKS), ("preference", "scalar"), (False, True), ("paper", "cpu"),
            (False, True), (False, True)):
        try:
            feedback_preset(env_id, feedback, sdp=sdp, scale=scale, human=human,
                            transfer=transfer)
        except ValueError:
            continue
        yield env_id, feedback, sdp, scale, human, transfer


PRESETS = list(_buildable())

# Each phrase a note uses to state a field, and the fields its numbers are, in order.
_PHRASES = {
    r"(\d+) learning steps after the (\d+) random steps": ("learning_steps", "random_steps"),
    r"feedback every (\d+) env steps": ("feedback_frequency",),
    r"the (\d+) labels \((\d+) a session\) are spent by learning step (\d+) of (\d+)":
        ("budget", "per_session", "budget_spent_by", "learning_steps"),
    r"(\d+) unsupervised exploration steps": ("unsup_steps",),
    r"budget (\d+) is chosen": ("budget",),
    r"budget (\d+), (\d+) queries per session, (\d+) epochs, (\w+) sampling":
        ("budget", "per_session", "max_epochs", "sampling"),
    r"the (\d+) random steps as the paper": ("random_steps",),
    r"input_standardization=(\w+)": ("input_standardization",),
    r"; (\w+) reward output in every phase": ("feedback_activation",),
    r"reward model (\d+)x": ("num_members",),
}


def _check(cfg) -> int:
    """Asserts every field-stating phrase of ``cfg.note`` states the field's value; returns
    how many numbers it checked."""
    values = cfg.note_values()
    assert "{" not in cfg.note and "}" not in cfg.note, cfg.note
    checked = 0
    for phrase, names in _PHRASES.items():
        for match in re.finditer(phrase, cfg.note):
            for name, stated in zip(names, match.groups(), strict=True):
                assert stated == str(values[name]), (name, stated, values[name], cfg.note)
                checked += 1
    return checked


@pytest.mark.parametrize("args", PRESETS, ids=lambda a: "-".join(map(str, a)))
def test_every_preset_note_states_its_own_fields(args):
    env_id, feedback, sdp, scale, human, transfer = args
    cfg = feedback_preset(env_id, feedback, sdp=sdp, scale=scale, human=human,
                          transfer=transfer)
    checked = _check(cfg)
    if scale == "cpu":
        assert checked >= 3, cfg.note  # a cpu note always states its schedule
    # An override rewrites the numbers: the note follows the fields, never the preset.
    changed = cfg.override(schedule={"learning_steps": 123_000, "feedback_frequency": 4_100,
                                     "random_steps": 7_300, "unsup_steps": 1_700},
                           queries={"budget": 37, "per_session": 3})
    assert _check(changed) == checked
    if checked:
        assert changed.note != cfg.note


def test_the_headline_runs_note_says_their_schedule():
    """The case that was wrong: the cpu cartpole preset with the headline's overrides."""
    cfg = feedback_preset("dmc:cartpole-swingup", sdp=True, scale="cpu").override(
        schedule={"learning_steps": 200_000, "feedback_frequency": 10_000})
    assert "200000 learning steps" in cfg.note and "feedback every 10000 env steps" in cfg.note
    assert "100000" not in cfg.note and "feedback every 5000" not in cfg.note
    # A note given explicitly replaces the preset's and is kept as given.
    assert cfg.override(note="mine", schedule={"random_steps": 5}).note == "mine"


_SAC_PHRASES = {
    r"(\d+)x(\d+) networks \(paper": ("depth", "width"),
    r"batch (\d+) \(paper": ("batch_size",),
    r"lr ([\d.e-]+)/([\d.e-]+)/([\d.e-]+) \(paper": ("actor_lr", "critic_lr", "alpha_lr"),
    r"(\d+) env steps for SAC alone": ("total_steps",),
    r"block collection \((\d+) env steps with the current policy, then (\d+) updates":
        ("frames_per_batch", "batch_updates"),
    r"moved every (\d+) update": ("target_update_freq",),
    r"actor_scale=(\w+)": ("actor_scale",),
}


def _check_sac(cfg) -> int:
    values = cfg.note_values()
    checked = 0
    for phrase, names in _SAC_PHRASES.items():
        for match in re.finditer(phrase, cfg.note):
            for name, stated in zip(names, match.groups(), strict=True):
                value = values[name]
                assert stated == (f"{value:g}" if isinstance(value, float) else str(value)), (
                    name, stated, value)
                checked += 1
    return checked


def _buildable_cpu_sac():
    """Every (env_id, experiment) that has a cpu SAC preset."""
    for env_id, experiment in itertools.product(sorted(TASKS), ("preference", "scalar", "human")):
        try:
            sac_preset(env_id, experiment, "cpu")
        except ValueError:
            continue
        yield env_id, experiment


def test_some_cpu_sac_presets_exist():
    assert len(list(_buildable_cpu_sac())) >= len(TASKS)


@pytest.mark.parametrize(("env_id", "experiment"), list(_buildable_cpu_sac()))
def test_every_cpu_sac_note_states_its_own_fields(env_id, experiment):
    cfg = sac_preset(env_id, experiment, "cpu")
    assert _check_sac(cfg) == 11
    changed = cfg.override(batch_size=96, hidden_sizes=[64, 64, 64], total_steps=77_000,
                           frames_per_batch=500, updates_per_step=2, actor_lr=1e-3)
    assert _check_sac(changed) == 11
    assert "batch 96" in changed.note and "then 1000 updates" in changed.note
