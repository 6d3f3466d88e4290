"""The Meta-World / transfer benchmarks' report: every arm tested against the first."""

import runpy
from pathlib import Path

import pytest

from sdp_torchrl.analysis import welch_test

ROOT = Path(__file__).resolve().parents[2]


def _report(*args):
    # By path, under another name: `import metaworld` must keep meaning the package.
    script = runpy.run_path(str(ROOT / "benchmarks" / "metaworld.py"), run_name="benchmark_mw")
    return script["report"](*args)


def _runs(finals, aucs):
    return [{"final_score": f, "auc": a, "command": f"cmd {i}"}
            for i, (f, a) in enumerate(zip(finals, aucs, strict=True))]


def test_every_arm_is_tested_against_the_first(tmp_path):
    results = {"pebble": _runs([1.0, 2.0, 3.0], [10.0, 12.0, 11.0]),
               "sdp+pebble": _runs([4.0, 6.0, 5.0], [20.0, 25.0, 22.0]),
               "sdp+pebble-target-data": _runs([2.0], [15.0])}
    text = _report("t", results, tmp_path / "r.md", None, "return")
    p = welch_test([4.0, 6.0, 5.0], [1.0, 2.0, 3.0])
    assert f"Welch p (sdp+pebble > pebble, final): one-sided {p:.3f}" in text
    p_auc = welch_test([20.0, 25.0, 22.0], [10.0, 12.0, 11.0], "two-sided")
    assert "(sdp+pebble > pebble, auc): one-sided" in text and f"two-sided {p_auc:.3f}" in text
    assert "sdp+pebble-target-data vs pebble: too few seeds for a test." in text
    assert text.count("    cmd ") == 7 and (tmp_path / "r.md").read_text() == text
    # By hand: means 5 and 2, both variances 1, t = 3 / sqrt(2/3) = 3.67 with 4 dof.
    assert p == pytest.approx(0.0107, abs=2e-4)
