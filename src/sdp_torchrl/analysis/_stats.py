"""The paper's statistics, with the definitions that reproduce its tables.

Recomputing the paper's DMControl rows shows which definitions it used:

* the 95% interval is ``1.96 * std(ddof=0) / sqrt(n)`` (not a t-interval);
* Welch's t-test (unequal variances) on the raw per-seed values, i.e. with the sample std
  (ddof=1), **one-sided** (SDP + X > X): cartpole PEBBLE gives 0.007 one-sided, the
  paper's value, against 0.013 two-sided;
* AUC is the sum of the evaluation scores at the 10k-step evaluations;
* Meta-World scores are success rates in %;
* the human study's demographic p-values (``tab:AUC_demographics``, ``tab:cs_vs_non_cs``)
  are Welch's test too, one-sided with H1: first row < second row, on groups of unequal
  size (``welch_from_ci_rows(..., n_b=...)``; ``analysis._human_stats`` says how).

:func:`paired_test` is for the human study, where each participant labels both arms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

Alternative = Literal["greater", "two-sided", "less"]


def final_score(scores: Sequence[float]) -> float:
    """The last evaluation of a run (the tables' "final performance")."""
    return float(np.asarray(scores, dtype=float)[-1])


def auc(scores: Sequence[float]) -> float:
    """Area under the learning curve as the paper's tables compute it: the plain sum of the
    evaluation scores (one every 10k env steps)."""
    return float(np.sum(np.asarray(scores, dtype=float)))


def learning_auc(steps: Sequence[int], scores: Sequence[float], start: int) -> float:
    """The AUC over the learning window: the sum of the evaluations after env step
    ``start`` (the random steps and the exploration; ``FeedbackConfig.run_length``).

    Not a paper statistic: the evaluations before ``start`` are of an untrained actor,
    the same in both arms of a seed, so they only add to both sides.

    Examples:
        >>> learning_auc([10, 20, 30], [1.0, 5.0, 7.0], start=10)
        12.0
    """
    steps_arr, scores_arr = np.asarray(steps), np.asarray(scores, dtype=float)
    return float(scores_arr[steps_arr > start].sum())


def score_at(steps: Sequence[int], scores: Sequence[float], step: int) -> float | None:
    """The evaluation at env step ``step`` (None if the run has none there): the score at
    equal learning steps, when ``step`` is counted from the end of the exploration.

    Examples:
        >>> score_at([10, 20], [1.0, 5.0], 20)
        5.0
    """
    for s, v in zip(steps, scores, strict=True):
        if int(s) == int(step):
            return float(v)
    return None


def ci95(values: Sequence[float]) -> float:
    """Half-width of the paper's 95% interval: ``1.96 * std(ddof=0) / sqrt(n)``."""
    v = np.asarray(values, dtype=float)
    return float(1.96 * v.std(ddof=0) / math.sqrt(len(v)))


def aligned_curves(steps: Sequence[Sequence[int]], scores: Sequence[Sequence[float]]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Runs' learning curves cut to the shortest run, so they can be averaged step by step.

    ``steps`` and ``scores`` hold one sequence per run (runs of one arm evaluate at the same
    steps). Returns the shortest run's steps and the curves stacked, one run per row.

        >>> steps, curves = aligned_curves([[10, 20, 30], [10, 20]], [[1.0, 2.0, 3.0], [3.0, 4.0]])
        >>> steps.tolist(), curves.mean(0).tolist()
        ([10, 20], [2.0, 3.0])
    """
    length = min(len(s) for s in scores)
    curves = np.stack([np.asarray(s[:length], dtype=float) for s in scores])
    return np.asarray(steps[0][:length]), curves


def ci95_curve(curves: np.ndarray) -> np.ndarray:
    """:func:`ci95` at every step of ``curves`` (one run per row), for a learning curve's band."""
    curves = np.asarray(curves, dtype=float)
    return 1.96 * curves.std(0, ddof=0) / math.sqrt(len(curves))


def welch_test(treatment: Sequence[float], baseline: Sequence[float],
               alternative: Alternative = "greater") -> float:
    """Welch's t-test p-value; ``"greater"`` (the paper's tables) tests treatment > baseline.

    Use ``alternative="two-sided"`` for the symmetric test, and say which one a table uses.
    """
    from scipy import stats  # here, not at the top: a training run (which plots its curve)
    # never tests, and scipy.stats is about a sixth of a recipe's start-up.

    return float(stats.ttest_ind(np.asarray(treatment, float), np.asarray(baseline, float),
                                 equal_var=False, alternative=alternative).pvalue)


def welch_from_ci_rows(mean_t: float, ci_t: float, mean_b: float, ci_b: float, n: int,
                       alternative: Alternative = "greater", *, n_b: int | None = None) -> float:
    """Welch p-value from two ``mean ± CI`` rows of the paper (n seeds each).

    Inverts the interval (std(ddof=0) = CI·√n / 1.96), converts to the sample std
    (×√(n/(n−1))) that a test on the raw values uses, and runs scipy's
    ``ttest_ind_from_stats``. Reproduces the paper's p-values.

    Args:
        mean_t: the treatment row's mean.
        ci_t: the treatment row's 95% half-width.
        mean_b: the baseline row's mean.
        ci_b: the baseline row's 95% half-width.
        n: the treatment row's size (and the baseline's unless ``n_b`` is given).
        alternative: ``"greater"`` tests treatment > baseline.
        n_b: the baseline row's size when it differs (the human study's demographic
            groups); None: ``n``.
    """
    n_b = n if n_b is None else n_b

    def sample_std(ci: float, size: int) -> float:
        return ci * math.sqrt(size) / 1.96 * math.sqrt(size / (size - 1))

    from scipy import stats

    return float(stats.ttest_ind_from_stats(mean_t, sample_std(ci_t, n), n, mean_b,
                                            sample_std(ci_b, n_b), n_b, equal_var=False,
                                            alternative=alternative).pvalue)


def paired_test(treatment: Sequence[float], baseline: Sequence[float],
                alternative: Alternative = "greater") -> float:
    """Paired t-test p-value (scipy's ``ttest_rel``) of treatment > baseline by default.

    For designs where each unit gives both values, as the human study's participants each
    label an SDP + PEBBLE and a PEBBLE run: the test runs on the per-unit differences, so
    what differs between participants cancels. NaN with fewer than 2 pairs.

    Args:
        treatment: one value per unit.
        baseline: the same units' values, in the same order.
        alternative: ``"greater"``, ``"two-sided"`` or ``"less"``.

    Raises:
        ValueError: if the two sequences differ in length.

    Examples:
        >>> round(paired_test([2.0, 3.0, 5.0], [1.0, 1.5, 2.0]), 4)
        0.0464
    """
    t, b = np.asarray(treatment, float), np.asarray(baseline, float)
    if t.shape != b.shape:
        raise ValueError(f"a paired test needs one baseline value per treatment value; got "
                         f"{len(t)} and {len(b)}.")
    if len(t) < 2:
        return float("nan")
    from scipy import stats

    return float(stats.ttest_rel(t, b, alternative=alternative).pvalue)
