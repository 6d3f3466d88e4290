"""sdp_torchrl.recipes: the helpers of the recipes' Hydra configs."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from sdp_torchrl.recipes import print_config_notes, register_resolvers, sdp_name, set_fields, slug


def test_set_fields_keeps_only_the_entries_a_user_set():
    section = OmegaConf.create({"lr": 0.1, "batch_size": None, "hidden_sizes": [64, 64], "tau": 0})
    # None means "keep the preset's value"; a falsy value such as 0 is still a setting.
    assert set_fields(section) == {"lr": 0.1, "hidden_sizes": [64, 64], "tau": 0}
    assert set_fields(OmegaConf.create({"lr": None})) == {}


@pytest.mark.parametrize(("text", "expected"), [
    ("dmc:walker-walk", "dmc_walker-walk"), ("a b/c", "a_b_c"), ("x.y_z-1", "x.y_z-1")])
def test_slug_keeps_only_file_name_safe_characters(text, expected):
    assert slug(text) == expected


def test_the_resolvers_name_run_folders():
    register_resolvers()
    register_resolvers()  # twice is harmless
    cfg = OmegaConf.create({"env_id": "dmc:cartpole-swingup", "sdp": False,
                            "run_dir": "runs/${slug:${env_id}}/${sdp_name:${sdp}}"})
    assert cfg.run_dir == "runs/dmc_cartpole-swingup/base"
    assert (sdp_name(True), sdp_name(False)) == ("sdp", "base")


def test_notes_then_the_overrides_are_printed(capsys):
    print_config_notes("sac", ("the cpu preset", ""), {"batch_size": 16, "tau": 0.01})
    assert capsys.readouterr().out.splitlines() == [
        "[sac] the cpu preset", "[sac] overridden on the command line: batch_size=16, tau=0.01"]
