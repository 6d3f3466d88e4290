"""The paper's final returns (mean ± 95% interval, n = 5), for figures that put ours beside
them. Keyed by (task, feedback, baseline method, budget); the values are
``(baseline mean, baseline interval, SDP mean, SDP interval)``.

Sources: ``tab:preference_learning_dmcontrol_final_performance`` (preferences) and
``tab:scalar_feedback_dmc_final_performance`` (scalar ratings; R-PEBBLE and Deep TAMER are
both compared with SDP + R-PEBBLE). ``tests/analysis/paper_final_rows.tex`` holds the rows
verbatim and ``tests/analysis/test_paper.py`` checks this table against them.
"""

from __future__ import annotations

PaperKey = tuple[str, str, str, int]

PAPER_FINAL: dict[PaperKey, tuple[float, float, float, float]] = {
    ("cartpole-swingup", "preference", "pebble", 48): (226.4, 136.35, 533.94, 57.71),
    ("cartpole-swingup", "preference", "rune", 48): (263.48, 176.2, 561.77, 108.17),
    ("cartpole-swingup", "preference", "surf", 48): (83.12, 44.53, 324.19, 179.8),
    ("cartpole-swingup", "preference", "mrn", 48): (151.05, 76.31, 644.03, 57.99),
    ("walker-walk", "preference", "pebble", 100): (173.9, 100.26, 490.07, 50.07),
    ("walker-walk", "preference", "rune", 100): (160.6, 61.85, 575.71, 104.52),
    ("walker-walk", "preference", "surf", 100): (202.1, 95.17, 435.99, 39.45),
    ("walker-walk", "preference", "mrn", 100): (215.14, 58.09, 672.3, 85.53),
    ("cheetah-run", "preference", "pebble", 200): (582.51, 67.62, 704.63, 102.27),
    ("cheetah-run", "preference", "rune", 200): (681.59, 68.05, 616.78, 279.34),
    ("cheetah-run", "preference", "surf", 200): (642.52, 84.3, 682.34, 65.08),
    ("cheetah-run", "preference", "mrn", 200): (728.36, 38.69, 748.99, 55.59),
    ("quadruped-walk", "preference", "pebble", 500): (350.24, 228.91, 753.18, 104.79),
    ("quadruped-walk", "preference", "rune", 500): (363.65, 163.93, 704.1, 102.16),
    ("quadruped-walk", "preference", "surf", 500): (550.51, 211.19, 767.78, 140.67),
    ("quadruped-walk", "preference", "mrn", 500): (200.12, 63.04, 733.83, 62.87),
    # The scalar table gives no budget: its keys carry 0, and any budget of ours matches.
    ("walker-walk", "scalar", "r-pebble", 0): (362.99, 181.23, 931.31, 36.59),
    ("cheetah-run", "scalar", "r-pebble", 0): (522.10, 238.87, 862.72, 49.13),
    ("quadruped-walk", "scalar", "r-pebble", 0): (543.92, 193.21, 777.38, 156.74),
    ("walker-walk", "scalar", "deep-tamer", 0): (33.10, 11.10, 931.31, 36.59),
    ("cheetah-run", "scalar", "deep-tamer", 0): (30.71, 16.26, 862.72, 49.13),
    ("quadruped-walk", "scalar", "deep-tamer", 0): (73.74, 48.38, 777.38, 156.74),
}


def paper_final(task: str, feedback: str, method: str, budget: int
                ) -> tuple[float, float, float, float] | None:
    """The paper's (baseline mean, interval, SDP mean, interval) for one of our tables, or
    None where the paper has no such row (a scalar table matches whatever its budget)."""
    if feedback == "scalar":
        budget = 0
    return PAPER_FINAL.get((task, feedback, method, budget))
