"""A benchmark's result files and their report (``benchmarks/metaworld.py``,
``benchmarks/transfer.py``): every arm tested against the first, the true return beside a
success rate, and the mean curves with the paper's band."""

import numpy as np
import pytest

from sdp_torchrl.analysis import mean_curve, result_curves, results_report, welch_test


def _runs(finals, aucs):
    return [{"final_score": f, "auc": a, "command": f"cmd {i}"}
            for i, (f, a) in enumerate(zip(finals, aucs, strict=True))]


def test_every_arm_is_tested_against_the_first(tmp_path):
    results = {"pebble": _runs([1.0, 2.0, 3.0], [10.0, 12.0, 11.0]),
               "sdp+pebble": _runs([4.0, 6.0, 5.0], [20.0, 25.0, 22.0]),
               "sdp+pebble-target-data": _runs([2.0], [15.0])}
    text = results_report("t", results, tmp_path / "r.md", None, "return")
    p = welch_test([4.0, 6.0, 5.0], [1.0, 2.0, 3.0])
    assert f"Welch p (sdp+pebble > pebble, final): one-sided {p:.3f}" in text
    p_auc = welch_test([20.0, 25.0, 22.0], [10.0, 12.0, 11.0], "two-sided")
    assert "(sdp+pebble > pebble, auc): one-sided" in text and f"two-sided {p_auc:.3f}" in text
    assert "sdp+pebble-target-data vs pebble: too few seeds for a test." in text
    assert text.count("    cmd ") == 7 and (tmp_path / "r.md").read_text() == text
    # By hand: means 5 and 2, both variances 1, t = 3 / sqrt(2/3) = 3.67 with 4 dof.
    assert p == pytest.approx(0.0107, abs=2e-4)


def test_the_true_return_is_reported_beside_the_success_rate(tmp_path):
    results = {"pebble": _runs([0.0, 0.0], [0.0, 0.0]), "sdp+pebble": _runs([0.0, 10.0], [0.0, 10.0])}
    for runs, returns in ((results["pebble"], [100.0, 140.0]), (results["sdp+pebble"], [300.0, 500.0])):
        for run, value in zip(runs, returns, strict=True):
            run.update(final_return=value, auc_return=2 * value)
    text = results_report("t", results, tmp_path / "r.md", None, "success rate (%)")
    assert "| pebble | 2 | 0.0 ± 0.0 | 0.0 ± 0.0 | - |" in text
    # By hand: 120 ± 1.96 * 20 / sqrt(2) = 27.7; 400 ± 1.96 * 100 / sqrt(2) = 138.6.
    assert "| pebble | 2 | 120.0 ± 27.7 | 240.0 ± 55.4 |" in text
    assert "| sdp+pebble | 2 | 400.0 ± 138.6 | 800.0 ± 277.2 |" in text
    p = welch_test([300.0, 500.0], [100.0, 140.0])
    assert f"Welch p (sdp+pebble > pebble, final_return): one-sided {p:.3f}" in text
    # Runs without a return (DMControl transfer pairs) get no second table.
    plain = results_report("t", {"pebble": _runs([1.0], [2.0])}, tmp_path / "s.md", None, "return")
    assert "true episode return" not in plain


def test_only_a_success_rate_gets_the_true_return_beside_it():
    steps = np.array([10_000, 20_000, 30_000])
    walker = {"eval/return": (steps, np.array([20.0, 40.0, 90.0]))}
    walker["eval/score"] = walker["eval/return"]
    out = result_curves(walker)
    # A DMControl score is the return: no second, identical table (walker transfer runs).
    assert "final_return" not in out and "returns" not in out
    assert out["final_score"] == 90.0 and out["auc"] == 150.0 and out["steps"] == steps.tolist()
    drawer = {"eval/return": (steps, np.array([300.0, 500.0, 700.0])),
              "eval/success_rate": (steps, np.array([0.0, 10.0, 20.0]))}
    drawer["eval/score"] = drawer["eval/success_rate"]
    out = result_curves(drawer)
    assert (out["final_score"], out["auc"]) == (20.0, 30.0)
    assert (out["final_return"], out["auc_return"]) == (700.0, 1500.0)
    assert out["returns"] == [300.0, 500.0, 700.0]


def test_the_report_plots_mean_curves_with_the_papers_band(tmp_path):
    runs = [{"steps": [10, 20, 30], "scores": [0.0, 10.0, 20.0], "returns": [1.0, 2.0, 3.0]},
            {"steps": [10, 20], "scores": [0.0, 30.0], "returns": [3.0, 6.0]}]
    steps, mean, half = mean_curve(runs, "scores")
    # Cut to the shorter run; by hand at 20 steps: mean 20, 1.96 * 10 / sqrt(2) = 13.86.
    assert list(steps) == [10, 20] and list(mean) == [0.0, 20.0]
    assert half == pytest.approx([0.0, 13.859], abs=1e-3)
    results = {"pebble": [{**r, "final_score": 0.0, "auc": 0.0, "command": "c"} for r in runs]}
    text = results_report("t", results, tmp_path / "r.md", None, "success rate (%)")
    assert (tmp_path / "r.png").stat().st_size > 0 and "![curves](r.png)" in text
    # Runs without curves (as in the other tests) get no figure.
    results_report("t", {"pebble": _runs([1.0], [2.0])}, tmp_path / "s.md", None, "return")
    assert not (tmp_path / "s.png").exists()
