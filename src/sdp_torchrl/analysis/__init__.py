"""Evaluation statistics as the paper computes them (AUC, 95% intervals, Welch tests)."""

from sdp_torchrl.analysis._stats import auc, ci95, final_score, welch_from_ci_rows, welch_test

__all__ = ["auc", "ci95", "final_score", "welch_from_ci_rows", "welch_test"]
