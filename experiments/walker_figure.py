"""Walker-walk on one page: the SAC oracle beside PEBBLE and SDP + PEBBLE, and their table.

    python experiments/walker_figure.py [--results results/studies]

One panel per setting, each reading two studies' committed snapshots: the cpu preset with
the paper's ReLU networks (``sac_oracle_walker``, ``walker_preference``) and gain cell A's
settings (``sac_oracle_walker_cell_a``, ``walker_cell_a``). Each seed is drawn thin, each
arm's mean (over the evaluations every seed reached) thick, so the gap between the feedback
arms and the oracle, the most the feedback could recover in the window, is read at a
glance. Writes ``<results>/walker.png`` and ``<results>/walker.md``: per setting, each
arm's final return and its reward model's correlation with the true reward after the first
and the last feedback session (``reward_model/true_corr``), mean ± 1.96·std(ddof=0)/√n, with
one-sided Welch p (SDP + PEBBLE > PEBBLE). A panel whose studies have no finished run yet is
left out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from sdp_torchrl.analysis import aligned_curves, ci95, load_runs, pyplot, save_figure, welch_test
from sdp_torchrl.training import read_metrics

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "studies"
LEARNING_START = 50_000  # the random steps of every walker study
# (panel title, oracle study, feedback study)
PANELS = (
    ("cpu preset, ReLU SAC (the paper's networks)", "sac_oracle_walker", "walker_preference"),
    ("gain cell A's settings (tanh SAC, Huber TD loss, raw inputs)", "sac_oracle_walker_cell_a",
     "walker_cell_a"),
)
# the table's measures (name, digits), in the order of table()'s per-run rows
MEASURES = (("final return", 1), ("reward correlation, first session", 2),
            ("reward correlation, last session", 2))
ARMS = (("oracle", "SAC oracle (true reward)", "black"), ("base", "PEBBLE", "tab:orange"),
        ("sdp", "SDP + PEBBLE", "tab:blue"))


def panel_arms(results: Path, oracle: str, feedback: str) -> dict[str, list]:
    """The finished runs of one panel by arm: ``oracle``, ``base`` (PEBBLE) and ``sdp``."""
    arms: dict[str, list] = {"oracle": [], "base": [], "sdp": []}
    for study in (oracle, feedback):
        runs_dir = results / study / "runs"
        for run in load_runs(runs_dir) if runs_dir.is_dir() else []:
            arm = "oracle" if run.feedback == "oracle" else ("sdp" if run.sdp else "base")
            arms[arm].append(run)
    return arms


def reward_correlations(run) -> tuple[float, float]:
    """The run's reward-model correlation with the true reward after its first and its
    last feedback session."""
    metrics = read_metrics(run.run_dir)
    if "reward_model/true_corr" not in metrics:
        sys.exit(f"{run.run_dir}/metrics.csv has no reward_model/true_corr rows: the table "
                 "needs feedback runs that logged their reward model's correlation.")
    _, values = metrics["reward_model/true_corr"]
    return float(values[0]), float(values[-1])


def _cell(values: list[float], digits: int) -> str:
    if len(values) == 1:
        return f"{values[0]:.{digits}f} (one seed)"
    return f"{np.mean(values):.{digits}f} ± {ci95(values):.{digits}f}"


def table(panels: list[tuple[str, dict[str, list]]]) -> list[str]:
    """One row per setting and measure: PEBBLE, SDP + PEBBLE, n and the one-sided p."""
    lines = ["| setting | measure | PEBBLE | SDP + PEBBLE | n | p (SDP + PEBBLE > PEBBLE) |",
             "|---|---|---|---|---|---|"]
    for title, arms in panels:
        base, sdp = arms["base"], arms["sdp"]
        if not base or not sdp:
            continue
        # per run: its final return, then its first and last reward correlation
        b_rows = [(float(r.scores[-1]), *reward_correlations(r)) for r in base]
        t_rows = [(float(r.scores[-1]), *reward_correlations(r)) for r in sdp]
        for i, (name, digits) in enumerate(MEASURES):
            b, t = [row[i] for row in b_rows], [row[i] for row in t_rows]
            p = f"{welch_test(t, b):.3f}" if min(len(b), len(t)) > 1 else "-"
            lines.append(f"| {title} | {name} | {_cell(b, digits)} | {_cell(t, digits)} | "
                         f"{len(b)} / {len(t)} | {p} |")
    return lines


def figure(results: Path = RESULTS) -> Path:
    """Draw every panel with a finished run into ``<results>/walker.png``, and write the
    table beside it."""
    plt = pyplot()
    panels = [(title, panel_arms(results, oracle, feedback))
              for title, oracle, feedback in PANELS]
    panels = [(title, arms) for title, arms in panels if any(arms.values())]
    if not panels:
        sys.exit(f"No finished walker run under {results} yet: run the studies of PANELS.")
    (results / "walker.md").write_text("\n".join([
        "# Walker-walk, 100 preferences, cpu preset", "",
        "Written by `python experiments/walker_figure.py` from the walker studies' snapshots "
        "(`sac_oracle_walker`, `walker_preference`, `sac_oracle_walker_cell_a`, "
        "`walker_cell_a`). Mean ± 1.96·std(ddof=0)/√n; p: Welch's test, one-sided. Reward "
        "correlation: the reward model's correlation with the true reward "
        "(`reward_model/true_corr`) after the first and the last of the five feedback sessions.",
        "", *table(panels), "", "![every walker run](walker.png)", ""]))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 3.8), squeeze=False,
                             sharey=True)
    for ax, (title, arms) in zip(axes[0], panels, strict=True):
        for key, label, color in ARMS:
            runs = arms[key]
            for run in runs:
                ax.plot(run.steps / 1000, run.scores, color=color, alpha=0.25, lw=0.8)
            if runs:
                steps, curves = aligned_curves([r.steps for r in runs], [r.scores for r in runs])
                ax.plot(steps / 1000, curves.mean(0), color=color, lw=2,
                        label=f"{label} (n={len(runs)})")
        ax.axvline(LEARNING_START / 1000, color="grey", lw=0.5, ls=":")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps (k); learning starts at the dotted line")
        ax.legend(fontsize=8, loc="upper left")
    axes[0][0].set_ylabel("true return (5 episodes)")
    fig.suptitle("walker-walk, 100 preferences, cpu preset", fontsize=10)
    return save_figure(fig, results / "walker.png")


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=RESULTS)
    out = figure(parser.parse_args(argv).results)
    print(out)
    return out


if __name__ == "__main__":
    main()
