"""The configuration page names every field a user can override, so it cannot fall behind
the dataclasses it describes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.loop import FeedbackConfig

PAGE = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"
# Fields a user does not set from the command line: the preset's own bookkeeping, and SAC
# values every preset shares (the paper's tab:SAC_hyperparams_same) that no recipe key exposes.
NOT_OPTIONS = {"scale", "note", "actor_betas", "critic_betas", "alpha_betas", "gamma",
               "actor_update_freq", "updates_per_step", "log_std_bounds", "total_steps"}


def _groups():
    """FeedbackConfig's field groups, as ``(name, dataclass)``."""
    for group in dataclasses.fields(FeedbackConfig):
        if dataclasses.is_dataclass(group.default_factory):
            yield group.name, group.default_factory


def _without_row(config) -> list[str]:
    """The option fields of ``config`` that no table row of the page names."""
    rows = [line for line in PAGE.read_text().splitlines() if line.startswith("|")]
    return [f.name for f in dataclasses.fields(config)
            if f.name not in NOT_OPTIONS and not any(f"`{f.name}`" in row for row in rows)]


@pytest.mark.parametrize("name, config", list(_groups()))
def test_every_feedback_field_has_a_row(name, config):
    missing = _without_row(config)
    assert not missing, f"docs/configuration.md has no row for fb.{name}.{missing}"


def test_every_sac_option_has_a_row():
    missing = _without_row(SACConfig)
    assert not missing, f"docs/configuration.md has no row for sac.{missing}"


def test_the_groups_are_found():
    # A FeedbackConfig whose groups were not recognised would let the test above pass empty.
    assert {name for name, _ in _groups()} == {"sdp", "reward_model", "queries", "schedule"}
