"""The demo runs both arms side by side, prints both finals and the gap, and plots both."""

import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_the_demo_runs_both_arms_and_reports_the_gap(tmp_path, capsys):
    demo = runpy.run_path(str(ROOT / "recipes" / "demo.py"), run_name="demo")
    result = demo["main"](["--random-steps", "200", "--learning-steps", "200",
                           "--out", str(tmp_path), "sac.hidden_sizes=[16,16]",
                           "fb.reward_model.hidden_sizes=[16]", "eval_episodes=1"])
    assert result["gap"] == result["SDP + PEBBLE"] - result["PEBBLE"]
    out = capsys.readouterr().out
    assert f"gap (SDP + PEBBLE minus PEBBLE): {result['gap']:+.1f}" in out
    assert (tmp_path / "comparison_seed0.png").stat().st_size > 0
    assert f"plot: {tmp_path / 'comparison_seed0.png'}" in out
    # Each arm's offline wandb run is named with the command that uploads it.
    for arm in ("sdp_pebble_seed0", "pebble_seed0"):
        assert f"wandb sync {tmp_path / arm / 'wandb'}/offline-run-" in out
    for arm in ("sdp_pebble_seed0", "pebble_seed0"):
        assert (tmp_path / arm / "summary.json").exists()
    # The demo's short window keeps the preset's feedback frequency (5% of the preset's
    # 100k window), so its 48 labels are spent by 30k learning steps; and the preset's
    # standardised reward inputs.
    import yaml

    config = yaml.safe_load((tmp_path / "sdp_pebble_seed0" / "config.yaml").read_text())
    assert config["resolved_feedback"]["schedule"]["feedback_frequency"] == 5000
    assert config["resolved_feedback"]["reward_model"]["input_standardization"] == "random_steps"


def test_the_demo_draws_the_committed_sac_oracle_curve_behind_the_arms(tmp_path, capsys):
    demo = runpy.run_path(str(ROOT / "recipes" / "demo.py"), run_name="demo")
    name, steps, scores = demo["oracle_curve"](0)
    assert "SAC oracle" in name and len(steps) == len(scores) > 5
    assert max(scores) > 700  # the oracle balances the pole: the curve the arms aim for
    assert demo["oracle_curve"](0, tmp_path / "missing.json") is None
    assert "no SAC oracle curve" in capsys.readouterr().out


def test_a_cell_of_the_gain_study_gives_both_arms_its_run_settings(tmp_path):
    demo = runpy.run_path(str(ROOT / "recipes" / "demo.py"), run_name="demo")
    settings = demo["cell_overrides"]("a")
    # The study file's fb. and sac. overrides, and nothing the demo sets itself.
    assert "sac.activation=tanh" in settings and "fb.reward_model.input_standardization=none" in settings
    assert all(o.startswith(("fb.", "sac.")) for o in settings)
    # A cell written on cell A as its base: A's settings with the cell's one change.
    relu = demo["cell_overrides"]("d")
    assert relu == [o.replace("activation=tanh", "activation=relu") for o in settings]
    (tmp_path / "gain_cell_a.yaml").write_text("grids: [{overrides: [seed=0]}]\n")
    with pytest.raises(SystemExit, match=r"No cell 'z': the gain study's cells are \['a'\]"):
        demo["cell_overrides"]("z", tmp_path)
    (tmp_path / "gain_cell_b.yaml").write_text("base: gain_cell_x\n")
    with pytest.raises(SystemExit, match=r"gain_cell_b.yaml: base 'gain_cell_x' is not a study"):
        demo["cell_overrides"]("b", tmp_path)
