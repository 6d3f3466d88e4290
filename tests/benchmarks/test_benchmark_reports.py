"""The feedback-efficiency benchmark's summary (the Meta-World / transfer benchmarks' report
is ``sdp_torchrl.analysis.results_report``: tests/analysis/test_results.py)."""

import runpy
from pathlib import Path

from sdp_torchrl.analysis import welch_test

ROOT = Path(__file__).resolve().parents[2]


def test_feedback_efficiency_summary_has_one_row_per_table(tmp_path):
    import json

    summary = runpy.run_path(str(ROOT / "benchmarks" / "feedback_efficiency.py"),
                             run_name="benchmark_fe")["summary"]
    table = tmp_path / "preference_x_budget48"
    table.mkdir()
    for arm, finals in (("pebble", [1.0, 3.0]), ("sdp+pebble", [4.0, 8.0])):
        for seed, final in enumerate(finals):
            (table / f"{arm}_seed{seed}.json").write_text(json.dumps({"final": final, "auc": 10 * final}))
    (tmp_path / "not_a_table").mkdir()  # no seed files: no row
    text = summary(tmp_path)
    rows = [line for line in text.splitlines() if line.startswith("| [")]
    assert len(rows) == 1 and (tmp_path / "README.md").read_text() == text
    assert (tmp_path / "summary.png").stat().st_size > 0 and "summary.png" in text
    # By hand: 2 ± 1.96 * 1 / sqrt(2) = 1.4; 6 ± 1.96 * 2 / sqrt(2) = 2.8.
    p = welch_test([4.0, 8.0], [1.0, 3.0])
    assert (f"| pebble | sdp+pebble | 2 / 2 | 2.0 ± 1.4 | 6.0 ± 2.8 | {p:.3f} | 20.0 ± 13.9 | "
            f"60.0 ± 27.7 | {p:.3f} |") in rows[0]
