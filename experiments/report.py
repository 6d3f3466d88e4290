"""Tables and figures of one experiment grid, from its run folders.

    python experiments/report.py preference_dmcontrol            # paper scale
    python experiments/report.py preference_dmcontrol --scale cpu
    python experiments/report.py NAME --runs DIR --out DIR          # elsewhere
    python experiments/report.py scalar_dmcontrol --join scalar_dmcontrol_deep_tamer sac_oracle_scalar

Every (method, feedback) arm found with and without SDP becomes a row per task: final
score and AUC as mean ± 1.96·std(ddof=0)/√n, Welch's one-sided p (SDP > baseline, the
paper's test) and the two-sided p. An ablation grid compares each arm with its baseline
arm, then each ablated arm with the full SDP arm (one-sided: full SDP is better); a
data-amount grid of SDP arms only compares each amount with the smallest one. Deep TAMER
rows compare it against SDP + R-PEBBLE, as the paper does. ``--join`` adds the runs
of other grids at the same scale on this grid's tasks (Deep TAMER's column, the SAC
oracle's curves). A transfer grid (``transfer_exp``) also compares SDP on prior-task data
with SDP on target-task data. Writes
``<out>/<name>_<scale>.md`` and ``.tex``, one learning-curve plot per task and bar charts of
the final score and of the AUC (``fig:preference_learning_exp`` shows AUC): X against
SDP + X per row, or, for an ablation or transfer grid, one bar per arm.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from sdp_torchrl.analysis import (
    arm_bars,
    bar_chart,
    compare,
    load_runs,
    plot_curves,
    to_latex,
    to_markdown,
)

ROOT = Path(__file__).resolve().parents[1]


def _baseline_variant(variant: str) -> str:
    """The variant an ablation arm is compared with: ``baseline``, keeping a ``_data<N>``
    suffix (a data-amount grid swept with baselines compares at equal amounts)."""
    _, sep, amount = variant.partition("_data")
    return f"baseline{sep}{amount}"


def _amount(variant: str) -> tuple[str, int] | None:
    """``("sdp", 5000)`` for ``sdp_data5000``; None for a variant without a data amount."""
    name, sep, amount = variant.partition("_data")
    return (name, int(amount)) if sep and amount.isdigit() else None


def _natural(arm) -> tuple:
    """A sort key that reads the numbers in an arm as numbers: budget60 before budget100,
    data5000 before data15000 (a plain string sort puts 100 before 60)."""
    # re.split with a group alternates text and digit runs, so the keys' fields line up.
    return tuple(int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(arm)))


def _smallest_amount(arms, arm):
    """The arm of ``arm``'s method, SDP switch and variant with the least sub-optimal data.

    The data-amount ablation has SDP arms only, as the paper's figure
    (``fig:sensitivity_ablation_plots``, rightmost), which asks whether more data beats the
    smallest amount. None if ``arm`` has no data amount.
    """
    own = _amount(arm[3])
    if own is None:
        return None
    same = [(amount[1], a) for a in arms if a[:3] == arm[:3]
            and (amount := _amount(a[3])) is not None and amount[0] == own[0]]
    return min(same)[1]


def ablation_comparisons(runs):
    """Rows of an ablation grid: within a variant, SDP against no SDP where both ran (the
    budget ablation); otherwise every variant against its ``baseline`` variant, or, in a
    grid of data amounts with no baseline arm at all, against the smallest amount. Then
    every ablated arm against the full ``sdp`` arm, the paper's ablation claim (full SDP
    beats an arm without a phase, with zero weights, fake inputs, ...)."""
    rows = []
    for env_id in sorted({r.env_id for r in runs}):
        arms = {r.arm for r in runs if r.env_id == env_id}
        for arm in sorted(arms, key=_natural):
            method, feedback, sdp, variant = arm
            if (method, feedback, False, variant) in arms and (method, feedback, True, variant) in arms:
                if sdp:
                    rows.append(compare(runs, env_id, (method, feedback, False, variant), arm))
                continue
            base = next((a for a in arms if a[:2] == (method, feedback)
                         and a[3] == _baseline_variant(variant)), None)
            if not any(a[:2] == (method, feedback) and a[3].startswith("baseline") for a in arms):
                base = _smallest_amount(arms, arm)
            if base is not None and base != arm:
                rows.append(compare(runs, env_id, base, arm))
        for arm in sorted(arms, key=_natural):
            full = (arm[0], arm[1], True, "sdp")
            if full in arms and arm[3] not in ("sdp", "baseline"):
                rows.append(compare(runs, env_id, arm, full))
    return rows


def transfer_comparisons(runs):
    """``fig:transfer_exp``'s rows: the ablation rows (PEBBLE against SDP on prior-task data
    and on target-task data), then SDP on target-task data against SDP on prior-task data,
    which the paper calls comparable (read the two-sided p)."""
    rows = ablation_comparisons(runs)
    for env_id in sorted({r.env_id for r in runs}):
        arms = {r.arm for r in runs if r.env_id == env_id}
        target = next((a for a in arms if a[2] and a[3] == "target_task"), None)
        prior = next((a for a in arms if a[2] and a[3] == "prior_task"), None)
        if target and prior:
            rows.append(compare(runs, env_id, target, prior))
    return rows


def comparisons(runs):
    """Every baseline/SDP pair present in ``runs``, per task."""
    if any(r.variant == "target_task" for r in runs):
        return transfer_comparisons(runs)
    if any(r.variant for r in runs):
        return ablation_comparisons(runs)
    rows = []
    for env_id in sorted({r.env_id for r in runs}):
        arms = {r.arm for r in runs if r.env_id == env_id}
        for method, feedback, sdp in sorted(arms):
            if sdp:
                continue
            if method == "deep_tamer":
                treatment = ("pebble", "scalar", True)
            elif (method, feedback, True) in arms:
                treatment = (method, feedback, True)
            else:
                continue
            if treatment in arms:
                rows.append(compare(runs, env_id, (method, feedback, False), treatment))
    return rows


def _bar_order(arm) -> tuple:
    """Baseline arms first, then the full SDP arm, then the ablated arms by name (numbers in
    a name by size: data amounts, budgets)."""
    # A 3-field arm (method, feedback, sdp) has no variant: one a report joins in from a
    # grid that is not an ablation, such as the main tables' runs.
    variant = arm[3] if len(arm) > 3 else ""
    rank = 0 if variant.startswith("baseline") else 1 if variant == "sdp" else 2
    # By variant first: a budget grid's two arms at one budget stand side by side.
    return (rank, _natural(variant), _natural(arm))


def main(argv: list[str] | None = None) -> list:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", help="the experiment config's name (experiments/<name>.yaml)")
    parser.add_argument("--scale", default="paper", choices=["paper", "cpu"])
    parser.add_argument("--runs", type=Path, default=None,
                        help="default: runs/experiments/<name>/<scale>")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "experiments")
    parser.add_argument("--join", nargs="+", default=[], metavar="NAME",
                        help="other grids whose runs on this grid's tasks join the report, "
                             "read from runs/experiments/<NAME>/<scale> (or beside --runs)")
    args = parser.parse_args(argv)
    runs_dir = args.runs or ROOT / "runs" / "experiments" / args.name / args.scale
    runs = load_runs(runs_dir)
    if not runs:
        sys.exit(f"No finished runs under {runs_dir}; run the grid first (see "
                 f"experiments/{args.name}.yaml).")
    tasks = {r.env_id for r in runs}
    for name in args.join:
        # A grid's folder is <root>/<name>/<scale>: the joined grid's lies beside it.
        joined = runs_dir.parent.parent / name / args.scale
        extra = [r for r in load_runs(joined) if r.env_id in tasks]
        if not extra:
            print(f"[report] no finished runs of {name} on these tasks under {joined}")
        runs += extra
    rows = comparisons(runs)
    stem = args.out / f"{args.name}_{args.scale}"
    stem.parent.mkdir(parents=True, exist_ok=True)
    command = "python experiments/report.py " + " ".join(argv if argv is not None else sys.argv[1:])
    header = (f"# {args.name} ({args.scale} scale)\n\nCommand: `{command}`  \n"
              f"Runs: `{runs_dir}`{' and ' + ', '.join(args.join) if args.join else ''} "
              f"({len(runs)} finished)\n\n")
    stem.with_suffix(".md").write_text(header + to_markdown(rows))
    stem.with_suffix(".tex").write_text(to_latex(rows, caption=f"{args.name} ({args.scale})."))
    for env_id in sorted({r.env_id for r in runs}):
        arms = sorted({r.arm for r in runs if r.env_id == env_id}, key=_natural)
        plot_curves(runs, env_id, arms, f"{stem}_{env_id.replace(':', '_')}.png")
    title = f"{args.name} ({args.scale})"
    if any(r.variant for r in runs):
        # An ablation or transfer grid: one bar per arm reads better than pairs that repeat
        # the baseline and the full SDP arm in every group.
        arms = sorted({r.arm for r in runs}, key=_bar_order)
        arm_bars(runs, arms, f"{stem}_bars.png", title=title)
        arm_bars(runs, arms, f"{stem}_auc_bars.png", what="auc", title=title)
    elif rows:
        bar_chart(rows, f"{stem}_bars.png", title=title)
        bar_chart(rows, f"{stem}_auc_bars.png", what="auc", title=title)
    print(stem.with_suffix(".md").read_text())
    return rows


if __name__ == "__main__":
    main()
