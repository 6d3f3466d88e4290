"""The bisection driver: one old setting back per step, finished runs skipped, a table."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bisection():
    return runpy.run_path(str(ROOT / "experiments" / "diagnostics" / "effect_bisection.py"), run_name="bisection")


def test_each_step_puts_back_one_old_setting_and_old_preset_puts_back_all(bisection):
    steps = bisection["STEPS"]
    singles = [o for name, o in steps.items() if name not in ("full", "old_preset")]
    assert steps["full"] == [] and all(len(o) == 1 for o in singles)
    # Every single step but the one that is no old setting (the Huber TD loss) is in the
    # old preset, and nothing else is.
    old = [o[0] for o in singles if o != ["sac.critic_loss=smooth_l1"]]
    assert sorted(steps["old_preset"]) == sorted(old)
    # Every override names a field the recipe really reads (a typo would be refused by
    # the config's override, but only at run time).
    from sdp_torchrl.agents import SACConfig
    from sdp_torchrl.loop import FeedbackConfig
    fb = FeedbackConfig()
    for override in [o[0] for o in singles]:
        group, *path = override.split("=")[0].split(".")
        if group == "sac":
            assert path[0] in SACConfig.__dataclass_fields__
        else:  # fb.<group>.<field>
            assert path[1] in type(getattr(fb, path[0])).__dataclass_fields__


def test_finished_runs_are_skipped_and_the_report_counts_the_plateau(bisection, tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    scores = {0: [16.0] * 5 + [150.0, 400.0, 550.0], 1: [16.0] * 5 + [150.0, 160.0, 170.0]}
    for seed, curve in scores.items():
        (results / f"full_seed{seed}.json").write_text(json.dumps({
            "final": curve[-1], "learning_auc": sum(curve[5:]), "best": max(curve[5:])}))
    pending = bisection["commands"](["full", "per_step"], [0, 1], tmp_path / "runs", results)
    assert [p[0].name for p in pending] == ["per_step_seed0.json", "per_step_seed1.json"]
    assert "sac.frames_per_batch=1" in pending[0][2] and "seed=0" in pending[0][2]
    text = bisection["report"](results, tmp_path / "r.md")
    row = next(line for line in text.splitlines() if line.startswith("| full "))
    finals = [550.0, 170.0]
    half = 1.96 * np.std(finals) / np.sqrt(2)
    assert f"| 2 | {np.mean(finals):.1f} ± {half:.1f} |" in row
    assert "| 1 of 2 |" in row and "550.0, 170.0" in row
    assert "per_step" not in text  # no finished seed yet: no row
