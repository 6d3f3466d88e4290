"""Evaluation statistics as the paper computes them, and its tables and figures.

Statistics (AUC, 95% intervals, Welch tests) in ``_stats``; reading run folders back
(:func:`load_runs`); table rows (:func:`compare`) in Markdown or LaTeX; learning curves
with 95% bands and bar charts; the appendix's other figures (state distributions around the
agent update phase, true reward of random data, reward-model weights) in ``_figures``.
"""

from sdp_torchrl.analysis._figures import (
    FigureData,
    plot_state_distributions,
    plot_true_reward_distribution,
    plot_weight_histograms,
)
from sdp_torchrl.analysis._plots import bar_chart, plot_curves
from sdp_torchrl.analysis._runs import RunRecord, load_runs, read_run
from sdp_torchrl.analysis._stats import auc, ci95, final_score, welch_from_ci_rows, welch_test
from sdp_torchrl.analysis._tables import Comparison, arm_title, compare, to_latex, to_markdown

__all__ = [
    "Comparison",
    "FigureData",
    "RunRecord",
    "arm_title",
    "auc",
    "bar_chart",
    "ci95",
    "compare",
    "final_score",
    "load_runs",
    "plot_curves",
    "plot_state_distributions",
    "plot_true_reward_distribution",
    "plot_weight_histograms",
    "read_run",
    "to_latex",
    "to_markdown",
    "welch_from_ci_rows",
    "welch_test",
]
