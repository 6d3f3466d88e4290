"""Evaluation statistics as the paper computes them, and its tables and figures.

Statistics (AUC, 95% intervals, Welch tests) in ``_stats``; reading run folders back
(:func:`load_runs`); table rows (:func:`compare`) in Markdown or LaTeX; learning curves
with 95% bands, one run's curve (:func:`plot_curve`, the recipes' ``curve.png``) and bar
charts; the appendix's other figures (state distributions around the agent update phase,
true reward of random data, reward-model weights) in ``_figures``; the
human study's participants (:func:`load_study`), its SDP + PEBBLE vs PEBBLE comparison with
a paired test, and its demographic breakdowns in ``_human``, ``_human_stats`` and
``_human_tables``; a benchmark's per-run result files and their report in ``_results``.
"""

from sdp_torchrl.analysis._figures import (
    FigureData,
    plot_state_distributions,
    plot_true_reward_distribution,
    plot_weight_histograms,
)
from sdp_torchrl.analysis._human import (
    ParticipantRecord,
    load_participant,
    load_study,
    read_survey,
)
from sdp_torchrl.analysis._human_stats import (
    Breakdown,
    GroupStats,
    StudyComparison,
    compare_study,
    demographic_breakdowns,
)
from sdp_torchrl.analysis._human_tables import (
    breakdown_latex,
    breakdown_markdown,
    comparison_markdown,
    participants_markdown,
)
from sdp_torchrl.analysis._paper import PAPER_FINAL, paper_final
from sdp_torchrl.analysis._plots import (
    arm_bars,
    bar_chart,
    headline_bars,
    plot_curve,
    plot_curves,
    plot_paired,
    plot_runs_with_labels,
    pyplot,
    save_figure,
)
from sdp_torchrl.analysis._runs import RunRecord, load_runs, read_run
from sdp_torchrl.analysis._stats import (
    aligned_curves,
    auc,
    ci95,
    ci95_curve,
    final_score,
    learning_auc,
    paired_test,
    score_at,
    welch_from_ci_rows,
    welch_test,
)
from sdp_torchrl.analysis._tables import (
    Comparison,
    arm_stats,
    arm_title,
    compare,
    to_latex,
    to_markdown,
)

__all__ = [
    "PAPER_FINAL",
    "Breakdown",
    "Comparison",
    "FigureData",
    "GroupStats",
    "ParticipantRecord",
    "RunRecord",
    "StudyComparison",
    "aligned_curves",
    "arm_bars",
    "arm_stats",
    "arm_title",
    "auc",
    "bar_chart",
    "breakdown_latex",
    "breakdown_markdown",
    "ci95",
    "ci95_curve",
    "compare",
    "compare_study",
    "comparison_markdown",
    "demographic_breakdowns",
    "final_score",
    "headline_bars",
    "learning_auc",
    "load_participant",
    "load_runs",
    "load_study",
    "paired_test",
    "paper_final",
    "participants_markdown",
    "plot_curve",
    "plot_curves",
    "plot_runs_with_labels",
    "plot_paired",
    "plot_state_distributions",
    "plot_true_reward_distribution",
    "plot_weight_histograms",
    "pyplot",
    "read_run",
    "score_at",
    "read_survey",
    "save_figure",
    "to_latex",
    "to_markdown",
    "welch_from_ci_rows",
    "welch_test",
]
