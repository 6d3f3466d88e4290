"""One run's learning curve, learning curves with 95% bands, bar charts like the paper's
preference-results figure, and the human study's per-participant pairs."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sdp_torchrl.analysis._human import PEBBLE_ARM, SDP_ARM
from sdp_torchrl.analysis._human_stats import StudyComparison
from sdp_torchrl.analysis._runs import RunRecord
from sdp_torchrl.analysis._stats import aligned_curves, ci95_curve
from sdp_torchrl.analysis._tables import Arm, Comparison, arm_stats, arm_title
from sdp_torchrl.training import read_metrics


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, *, bottom: float = 0.0) -> Path:
    """Lay ``fig`` out, write it to ``path`` (folders made) at the project's 110 dpi, close it.

    ``bottom``: the fraction of the figure's height kept free under the axes for a note.
    """
    fig.tight_layout(rect=(0, bottom, 1, 1))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path


def plot_curve(run_dir: str | Path, title: str, key: str = "eval/score") -> Path:
    """Plots one run's evaluation curve from its ``metrics.csv`` to ``run_dir/curve.png``.

    The labels used so far (``feedback/labels``), where the run logged them, are drawn as a
    grey step line on a second axis.

    Args:
        run_dir: the run's folder, holding ``metrics.csv``.
        title: the figure's title.
        key: the metric on the main axis.

    Returns:
        The path of the written figure.

    Examples:
        >>> from sdp_torchrl.training import RunLogger
        >>> import tempfile
        >>> run_dir = tempfile.mkdtemp()
        >>> logger = RunLogger(run_dir, wandb_mode="disabled")
        >>> logger.log({"eval/score": 1.0}, 100); logger.log({"eval/score": 2.0}, 200)
        >>> logger.close()
        >>> plot_curve(run_dir, "a run").name
        'curve.png'
    """
    plt = pyplot()
    metrics = read_metrics(run_dir)
    fig, ax = plt.subplots(figsize=(6, 4))
    if key in metrics:
        steps, values = metrics[key]
        ax.plot(steps, values, marker="o")
    if "feedback/labels" in metrics:
        twin = ax.twinx()
        steps, labels = metrics["feedback/labels"]
        twin.step(steps, labels, where="post", color="gray", alpha=0.5)
        twin.set_ylabel("labels used", color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel(key)
    ax.set_title(title)
    return save_figure(fig, Path(run_dir) / "curve.png")


def plot_curves(runs: Sequence[RunRecord], env_id: str, arms: Sequence[Arm],
                path: str | Path, *, title: str = "") -> Path:
    """Mean evaluation score per arm with the paper's 95% band (1.96·std(ddof=0)/√n).

    Each arm's curves are cut to its shortest run. Arms without runs are left out.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for arm in arms:
        group = [r for r in runs if r.env_id == env_id and r.arm == arm]
        if not group:
            continue
        steps, curves = aligned_curves([r.steps for r in group], [r.scores for r in group])
        mean = curves.mean(0)
        half = ci95_curve(curves)
        ax.plot(steps, mean, label=f"{arm_title(arm)} (n={len(group)})")
        ax.fill_between(steps, mean - half, mean + half, alpha=0.2)
    ax.set_xlabel("env steps")
    metaworld = env_id.startswith("metaworld:")
    ax.set_ylabel("success rate (%)" if metaworld else "episode return (true reward)")
    ax.set_title(title or env_id)
    ax.legend()
    return save_figure(fig, path)


def bar_chart(rows: Sequence[Comparison], path: str | Path, *, what: str = "final",
              title: str = "") -> Path:
    """Grouped bars, baseline against SDP arm, one group per row, with 95% error bars."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(4, 1.6 * len(rows)), 4))
    x = np.arange(len(rows))
    width = 0.38
    for offset, side in ((-width / 2, "baseline"), (width / 2, "treatment")):
        stats = [getattr(r, what)[side] for r in rows]
        ax.bar(x + offset, [s[0] for s in stats], width, yerr=[s[1] for s in stats],
               capsize=3, label="SDP + X" if side == "treatment" else "X")
    ax.set_xticks(x, [f"{arm_title(r.baseline)}\n{r.env_id.split(':', 1)[1]}" for r in rows],
                  fontsize=8)
    ax.set_ylabel("final score" if what == "final" else "AUC")
    ax.set_title(title)
    ax.legend()
    return save_figure(fig, path)


def arm_bars(runs: Sequence[RunRecord], arms: Sequence[Arm], path: str | Path, *,
             what: str = "final", title: str = "") -> Path:
    """One bar per arm (mean with its 95% error bar, n under the name), one panel per task:
    an ablation grid's arms side by side, SDP arms in one colour and the others in another.

    Args:
        runs: the finished runs.
        arms: the arms, in the order the bars are drawn.
        path: the image to write.
        what: ``"final"`` or ``"auc"`` (:func:`arm_stats`).
        title: the figure's title.

    Raises:
        ValueError: if no run belongs to ``arms``.
    """
    tasks = sorted({r.env_id for r in runs if r.arm in set(arms)})
    if not tasks:
        raise ValueError(f"No finished run of the arms {[arm_title(a) for a in arms]}.")
    plt = pyplot()
    fig, axes = plt.subplots(1, len(tasks), squeeze=False,
                             figsize=(max(5.0, 1.4 * len(arms)) * len(tasks), 4.5))
    for ax, env_id in zip(axes[0], tasks, strict=True):
        stats = arm_stats(runs, env_id, arms, what)
        x = np.arange(len(stats))
        ax.bar(x, [s[1] for s in stats], yerr=[s[2] for s in stats], capsize=3,
               color=["tab:orange" if s[0][2] else "tab:blue" for s in stats])
        ax.set_xticks(x, [f"{arm_title(s[0])}\n(n={s[3]})" for s in stats], rotation=30,
                      ha="right", fontsize=8)
        ax.set_ylabel("final score" if what == "final" else "AUC")
        ax.set_title(env_id)
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_paired(comparison: StudyComparison, path: str | Path, *, title: str = "") -> Path:
    """Each participant's PEBBLE and SDP + PEBBLE values joined by a line (final score and
    AUC), with the means: the human study's within-participant design, one panel each.

    Args:
        comparison: one task's :func:`compare_study` result.
        path: the image to write.
        title: the figure's title; default: the task and the number of participants.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8, 4))
    for ax, what, values in ((axes[0], "final score", comparison.final),
                             (axes[1], f"AUC ({comparison.evaluations} evaluations)",
                              comparison.auc)):
        for i, name in enumerate(comparison.participants):
            pair = (values[PEBBLE_ARM][i], values[SDP_ARM][i])
            ax.plot((0, 1), pair, color="0.6", marker="o", lw=1)
            ax.annotate(name, (1, pair[1]), xytext=(4, 0), textcoords="offset points",
                        fontsize=7, va="center")
        if comparison.participants:
            ax.plot((0, 1), (np.mean(values[PEBBLE_ARM]), np.mean(values[SDP_ARM])),
                    color="k", marker="s", lw=2, label="mean")
            ax.legend(loc="best")
        ax.set_xticks((0, 1), ("PEBBLE", "SDP + PEBBLE"))
        ax.set_xlim(-0.3, 1.4)
        ax.set_ylabel(what)
    fig.suptitle(title or f"{comparison.env_id} (n = {len(comparison.participants)})")
    return save_figure(fig, path)


def headline_bars(rows: Sequence[dict], path: str | Path, *, title: str = "",
                  note: str = "") -> Path:
    """Final returns of our tables beside the paper's: one group per table, four bars
    (paper X, paper SDP + X, ours X, ours SDP + X), each with its 95% error bar.

    Args:
        rows: one dict per table: ``label`` (the group's name), ``ours`` (``(base mean,
            interval, n, SDP mean, interval, n)``) and ``paper`` (``(base mean, interval,
            SDP mean, interval)`` of :data:`~sdp_torchrl.analysis._paper.PAPER_FINAL`, or
            None where the paper has no such row: its bars are left out).
        path: the image to write.
        title: the figure's title.
        note: a line under the figure (say, where the paper's bars are left out and why).
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.5, 2.6 * len(rows)), 5.0))
    width = 0.2
    bars = (("paper X", "tab:blue", 0.35), ("paper SDP + X", "tab:orange", 0.35),
            ("ours X", "tab:blue", 1.0), ("ours SDP + X", "tab:orange", 1.0))
    for i, row in enumerate(rows):
        paper, ours = row["paper"], row["ours"]
        values = [None if paper is None else paper[0:2], None if paper is None else paper[2:4],
                  ours[0:2], ours[3:5]]
        for j, ((name, colour, alpha), value) in enumerate(zip(bars, values, strict=True)):
            if value is None:
                continue
            ax.bar(i + (j - 1.5) * width, value[0], width, yerr=value[1], capsize=3,
                   color=colour, alpha=alpha, label=name if i == 0 or paper is None else None)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    ax.legend(unique.values(), unique.keys(), fontsize=8)
    ax.set_xticks(np.arange(len(rows)),
                  [f"{row['label']}\n(ours: n = {row['ours'][2]} / {row['ours'][5]})" for row in rows],
                  fontsize=8)
    ax.set_ylabel("final return (mean, 95% interval)")
    ax.set_title(title)
    if note:
        fig.text(0.01, 0.01, note, fontsize=7, wrap=True, va="bottom")
    return save_figure(fig, path, bottom=0.08 if note else 0.0)


def plot_runs_with_labels(run_dirs: dict[str, str | Path], path: str | Path, *,
                          title: str = "",
                          reference: tuple[str, Sequence[float], Sequence[float]] | None = None,
                          ) -> Path:
    """Evaluation curves of a few runs in one axes, and on a second axis the labels each
    had received by then (``feedback/labels``), so a gap can be read against the feedback
    that bought it.

    Args:
        run_dirs: legend name -> run folder (with its ``metrics.csv``).
        path: the image to write.
        title: the figure's title.
        reference: ``(legend name, env steps, scores)`` of a curve drawn grey behind the
            runs (the SAC oracle's, which sees the true reward); None: none.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    labels_ax = ax.twinx()
    if reference is not None:
        name, steps, scores = reference
        ax.plot(steps, scores, color="grey", alpha=0.6, lw=1.5, label=name)
    for (name, run_dir), colour in zip(run_dirs.items(), ("tab:orange", "tab:blue", "tab:green",
                                                          "tab:red"), strict=False):
        metrics = read_metrics(run_dir)
        if "eval/score" in metrics:
            ax.plot(*metrics["eval/score"], marker="o", ms=3, color=colour, label=name)
        if "feedback/labels" in metrics:
            labels_ax.step(*metrics["feedback/labels"], where="post", color=colour, alpha=0.4,
                           linestyle="--")
    ax.set_xlabel("env steps (random steps included)")
    ax.set_ylabel("episode return (true reward)")
    labels_ax.set_ylabel("labels received (dashed)")
    labels_ax.set_ylim(bottom=0)
    ax.set_title(title)
    ax.legend(loc="upper left")
    return save_figure(fig, path)
