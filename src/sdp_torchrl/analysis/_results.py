"""A benchmark's per-run results (curve, final score, AUC, the exact command) and their
report: a Markdown table per arm with Welch's test of every arm against the first, and the
mean curves with 95% bands (``benchmarks/metaworld.py``, ``benchmarks/transfer.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sdp_torchrl.analysis._plots import _pyplot, _save
from sdp_torchrl.analysis._stats import auc, ci95, ci95_curve, final_score, welch_test


def result_curves(metrics: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict:
    """A run's evaluation curve, final score and AUC (from ``read_metrics``), and, where the
    score is a success rate (Meta-World), the true return's too. A DMControl score *is* the
    return, so it gets no second curve.

    Args:
        metrics: the run's metrics, as :func:`~sdp_torchrl.training.read_metrics` reads them.

    Examples:
        >>> steps = np.array([10, 20])
        >>> result_curves({"eval/score": (steps, np.array([1.0, 3.0]))})["final_score"]
        3.0
    """
    steps, scores = metrics["eval/score"]
    out = {"steps": steps.tolist(), "scores": scores.tolist(),
           "final_score": final_score(scores), "auc": auc(scores)}
    if "eval/success_rate" in metrics:
        returns = metrics["eval/return"][1]
        out.update(returns=returns.tolist(), final_return=final_score(returns),
                   auc_return=auc(returns))
    return out


def results_report(title: str, results: dict[str, list[dict]], path: Path,
                   paper: dict[str, tuple[float, float]] | None = None,
                   metric: str = "score") -> str:
    """Writes a markdown table of final score and AUC per arm, with Welch's test.

    Args:
        title: the report's heading.
        results: arm name -> its runs' results (each as
            :func:`~sdp_torchrl.recipes.run_recipe_process` returns it).
        path: the markdown file.
        paper: arm name -> the paper's (mean, CI) final score, if it gives one.
        metric: what the score is, for the table header.

    Returns:
        The markdown text.
    """
    lines = [f"# {title}", "", f"| arm | seeds | final {metric} | AUC | paper final |",
             "|---|---|---|---|---|"]
    for arm, runs in results.items():
        ref = paper.get(arm) if paper else None
        lines.append(f"| {arm} | {len(runs)} | {_mean_ci(runs, 'final_score')} | "
                     f"{_mean_ci(runs, 'auc')} | {f'{ref[0]} ± {ref[1]}' if ref else '-'} |")
    lines += ["", *_tests(results, ("final_score", "auc"))]
    everyone = [r for runs in results.values() for r in runs]
    if everyone and all("final_return" in r for r in everyone):
        # Not a paper statistic: at reduced scale success often stays at 0 in both arms,
        # and the true return still shows which way the arms differ.
        lines += ["", "Secondary, not in the paper's tables: the true episode return (Meta-World's "
                  "reward, up to 10 per step).", "", "| arm | seeds | final return | AUC of return |",
                  "|---|---|---|---|"]
        lines += [f"| {arm} | {len(runs)} | {_mean_ci(runs, 'final_return')} | "
                  f"{_mean_ci(runs, 'auc_return')} |" for arm, runs in results.items()]
        lines += ["", *_tests(results, ("final_return", "auc_return"))]
    lines += ["", "Commands:", ""]
    lines += [f"    {r['command']}" for runs in results.values() for r in runs]
    figure = path.with_suffix(".png")
    if plot_results(title, results, figure, metric):
        lines[2:2] = [f"![curves]({figure.name})", ""]
    text = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return text


def mean_curve(runs: list[dict], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps, mean and 95% half-width (``ci95_curve``) of the runs' ``key`` curve, cut to the
    shortest run.

    Args:
        runs: result dicts with ``"steps"`` and ``key``.
        key: the curve, e.g. ``"scores"``.
    """
    length = min(len(r[key]) for r in runs)
    stacked = np.array([r[key][:length] for r in runs], dtype=float)
    return np.asarray(runs[0]["steps"][:length]), stacked.mean(0), ci95_curve(stacked)


def plot_results(title: str, results: dict[str, list[dict]], path: Path, metric: str) -> bool:
    """Learning curves with 95% bands per arm: the score, and beside it the true return
    where the runs have one. Returns False (and writes nothing) when no run has a curve.

    Args:
        title: the figure's title.
        results: arm name -> its runs' results.
        path: the figure's file.
        metric: what the score is, for the axis.
    """
    curved = {arm: [r for r in runs if "steps" in r] for arm, runs in results.items()}
    curved = {arm: runs for arm, runs in curved.items() if runs}
    if not curved:
        return False
    plt = _pyplot()
    panels = [("scores", metric)]
    if all("returns" in r for runs in curved.values() for r in runs):
        panels.append(("returns", "true episode return"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4), squeeze=False)
    for ax, (key, label) in zip(axes[0], panels, strict=True):
        for arm, runs in curved.items():
            steps, mean, half = mean_curve(runs, key)
            ax.plot(steps, mean, label=f"{arm} (n={len(runs)})")
            ax.fill_between(steps, mean - half, mean + half, alpha=0.2)
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        if "%" in label:  # the whole range: a flat 0 reads as "never succeeded"
            ax.set_ylim(-2, 102)
        ax.legend()
    fig.suptitle(title)
    _save(plt, fig, path)
    return True


def _mean_ci(runs: list[dict], key: str) -> str:
    values = [r[key] for r in runs]
    return f"{np.mean(values):.1f} ± {ci95(values):.1f}" if values else "-"


def _tests(results: dict[str, list[dict]], keys: tuple[str, ...]) -> list[str]:
    """Welch's test of every arm against the first (the baseline), one line per key."""
    arms, lines = list(results), []
    for arm in arms[1:]:
        if min(len(results[arm]), len(results[arms[0]])) < 2:
            lines.append(f"{arm} vs {arms[0]}: too few seeds for a test.")
            continue
        for what in keys:
            treat, base = ([r[what] for r in results[a]] for a in (arm, arms[0]))
            lines.append(f"Welch p ({arm} > {arms[0]}, {what.replace('_score', '')}): "
                         f"one-sided {welch_test(treat, base):.3f}, two-sided "
                         f"{welch_test(treat, base, 'two-sided'):.3f}  ")
    return lines
