"""The cell table of "What carries SDP's gain": arms read right, p-values as Welch's."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments"))
import gain_table  # noqa: E402


def _arm(finals, seeds=None):
    steps = np.array([50_000, 60_000, 70_000])
    return gain_table.Arm(seeds or list(range(len(finals))), [steps] * len(finals),
                          [np.array([57.0, f / 2, f]) for f in finals])


def test_the_reference_loops_lines_land_on_the_librarys_step_axis(tmp_path):
    path = tmp_path / "res.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in (
        {"method": "sdp", "seed": 3, "log": [{"pretrain_epochs": 1},
                                            {"step": 10_000, "eval": 120.0}]},
        {"method": "pebble", "seed": 3, "log": [{"step": 10_000, "eval": 80.0}]})) + "\n")
    arms = gain_table.reference_arms(path)
    assert arms[("ref", True)].seeds == [3] and arms[("ref", False)].finals() == [80.0]
    assert arms[("ref", True)].steps[0].tolist() == [60_000]  # 50k random steps before


def test_each_comparison_is_a_one_sided_welch_test_and_missing_arms_are_left_out():
    sdp, base = [534.0, 542.0, 586.0], [143.0, 164.0, 171.0]
    rows = gain_table.table({("A", True): _arm(sdp), ("A", False): _arm(base)})
    assert len(rows) == 3  # header, rule, and A's row: no other cell has both arms
    cells = [c.strip() for c in rows[2].split("|")]
    p = stats.ttest_ind(sdp, base, equal_var=False, alternative="greater").pvalue
    assert p < 1e-3 and cells[7] == f"{p:.0e}" and cells[4] == "3 / 3"  # not "0.000"
    half = 1.96 * np.std(sdp) / np.sqrt(3)
    assert cells[5] == f"{np.mean(sdp):.1f} ± {half:.1f}"
    # The learning AUC sums the evaluations after the random steps only (not the 57).
    auc = [f / 2 + f for f in sdp]
    assert cells[8] == f"{np.mean(auc):.1f} ± {1.96 * np.std(auc) / np.sqrt(3):.1f}"


def test_an_arm_of_one_seed_shows_its_value_and_no_interval_nor_p():
    rows = gain_table.table({("A", True): _arm([534.0, 542.0]), ("C1", True): _arm([136.1])})
    cells = [c.strip() for c in rows[2].split("|")]
    assert cells[4] == "2 / 1" and cells[6] == "136.1 (one seed)"
    assert cells[7] == "-" and cells[10] == "-"


def test_the_reference_loops_rerun_rounds_to_its_published_evaluations():
    """The reference loop's runs in the table are its published (rounded) evaluations; the
    rerun kept beside them must agree with them at every evaluation of every rerun seed."""
    folder = ROOT / "results" / "studies" / "gain_reference"
    published = gain_table.reference_arms(folder / "runs.jsonl")
    rerun = gain_table.reference_arms(folder / "rerun.jsonl")
    assert len(rerun[("ref", True)].seeds) >= 1 and len(rerun[("ref", False)].seeds) >= 1
    for key, arm in rerun.items():
        for seed, steps, scores in zip(arm.seeds, arm.steps, arm.scores, strict=True):
            i = published[key].seeds.index(seed)
            assert steps.tolist() == published[key].steps[i].tolist()
            assert np.round(scores).tolist() == published[key].scores[i].tolist(), (key, seed)
