"""What carries SDP's gain: one table and one figure over the cell studies.

    python experiments/gain_table.py [--reference results/studies/gain_reference/runs.jsonl]

Each cell is a study, ``experiments/studies/gain_cell_<x>.yaml``: cell A runs the reference
loop's settings in the library, every other cell changes one thing of A (G one thing of F,
itself A's PEBBLE without its critic reset; H one thing of G). This script reads
the cells' committed snapshots (``results/studies/gain_cell_<x>/runs/``), compares each
cell's arms with the comparison the cell exists for, and writes
``results/studies/gain_cells.md`` (the table) and ``gain_cells.png`` (every cell's curves on
one page). ``--reference`` adds the reference loop's own runs (the JSON lines its
``--out`` appends) as the check of cell A.

Statistics: final return (the last evaluation) and learning AUC (the sum of the
evaluations after the 50k random steps), mean ± 1.96·std(ddof=0)/√n; p: Welch's test,
one-sided (the first arm of the comparison > the second).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sdp_torchrl.analysis import (
    aligned_curves,
    ci95,
    learning_auc,
    load_runs,
    pyplot,
    save_figure,
    welch_test,
)

ROOT = Path(__file__).resolve().parents[1]

RESULTS = ROOT / "results" / "studies"
LEARNING_START = 50_000  # the random steps: the learning window starts after them


@dataclass(frozen=True)
class Cell:
    name: str
    change: str  # its one-line difference from cell A


CELLS = (
    Cell("A", "the reference loop's settings (raw inputs, tanh SAC, Huber TD loss)"),
    Cell("B", "PEBBLE's random steps out of its query pool"),
    Cell("C1", "SDP without reward pre-training"),
    Cell("C2", "SDP without the agent update phase"),
    Cell("D", "ReLU SAC networks (the paper's)"),
    Cell("D2", "the l2 TD loss (the paper's)"),
    Cell("E", "reward inputs standardised by the random steps"),
    Cell("F", "PEBBLE without its critic reset after the first session"),
    Cell("G", "F's PEBBLE with SDP's agent update phase, on its untrained reward model"),
    Cell("H", "G's PEBBLE with its random steps out of its query pool"),
)
# (first arm, second arm, what the comparison asks); an arm is (cell, sdp), "ref" the
# reference loop's own runs.
COMPARISONS = (
    (("ref", True), ("ref", False), "the reference loop itself: SDP + PEBBLE > PEBBLE"),
    (("A", True), ("A", False), "A: SDP + PEBBLE > PEBBLE"),
    (("B", False), ("A", False), "B: a pool without random steps helps PEBBLE"),
    (("A", True), ("B", False), "B: SDP + PEBBLE > PEBBLE without random steps in its pool"),
    (("A", True), ("C1", True), "C1: pre-training adds to SDP"),
    (("C1", True), ("A", False), "C1: SDP without pre-training > PEBBLE"),
    (("A", True), ("C2", True), "C2: the agent update phase adds to SDP"),
    (("C2", True), ("A", False), "C2: SDP without the agent update phase > PEBBLE"),
    (("D", True), ("D", False), "D: SDP + PEBBLE > PEBBLE with ReLU SAC"),
    (("A", True), ("D", True), "D: tanh SAC networks add to SDP"),
    (("D2", True), ("D2", False), "D2: SDP + PEBBLE > PEBBLE with the l2 TD loss"),
    (("A", True), ("D2", True), "D2: the Huber TD loss adds to SDP"),
    (("E", True), ("E", False), "E: SDP + PEBBLE > PEBBLE with standardised inputs"),
    (("E", False), ("A", False), "E: standardised inputs help PEBBLE"),
    (("E", True), ("A", True), "E: standardised inputs help SDP + PEBBLE"),
    (("F", False), ("A", False), "F: PEBBLE without its critic reset > PEBBLE"),
    (("A", True), ("F", False), "F: SDP + PEBBLE > PEBBLE without its critic reset"),
    (("G", False), ("F", False), "G: the agent update phase helps PEBBLE (no critic reset)"),
    (("G", False), ("A", False), "G: PEBBLE with the agent update phase > PEBBLE"),
    (("A", True), ("G", False), "G: SDP + PEBBLE > PEBBLE with the agent update phase"),
    (("H", False), ("G", False), "H: SDP's pool helps PEBBLE with the agent update phase"),
    (("H", False), ("A", False), "H: PEBBLE with the phase and SDP's pool > PEBBLE"),
    (("C1", True), ("H", False), "H: r_min labels during the phase add to H (C1 > H)"),
    (("A", True), ("H", False), "H: SDP + PEBBLE > PEBBLE with the phase and SDP's pool"),
)


@dataclass
class Arm:
    """One arm's seeds: their evaluation steps and scores."""

    seeds: list[int]
    steps: list[np.ndarray]
    scores: list[np.ndarray]

    def finals(self) -> list[float]:
        return [float(s[-1]) for s in self.scores]

    def aucs(self) -> list[float]:
        return [learning_auc(st, sc, LEARNING_START) for st, sc in zip(self.steps, self.scores,
                                                                       strict=True)]


def cell_arms(results: Path = RESULTS) -> dict[tuple[str, bool], Arm]:
    """Every finished run of every cell study, by (cell, sdp)."""
    arms: dict[tuple[str, bool], Arm] = {}
    for cell in CELLS:
        runs_dir = results / f"gain_cell_{cell.name.lower()}" / "runs"
        for run in sorted(load_runs(runs_dir) if runs_dir.is_dir() else [],
                          key=lambda r: (r.sdp, r.seed)):
            arm = arms.setdefault((cell.name, run.sdp), Arm([], [], []))
            arm.seeds.append(run.seed)
            arm.steps.append(np.asarray(run.steps))
            arm.scores.append(np.asarray(run.scores, dtype=float))
    return arms


def reference_arms(path: Path) -> dict[tuple[str, bool], Arm]:
    """The reference loop's runs (its ``--out`` JSON lines), on the library's step axis
    (its evaluations count learning steps; the library's count the random steps too)."""
    arms: dict[tuple[str, bool], Arm] = {}
    for line in path.read_text().splitlines():
        run = json.loads(line)
        evals = [r for r in run["log"] if "eval" in r]
        arm = arms.setdefault(("ref", run["method"] == "sdp"), Arm([], [], []))
        arm.seeds.append(int(run["seed"]))
        arm.steps.append(np.asarray([r["step"] + LEARNING_START for r in evals]))
        arm.scores.append(np.asarray([r["eval"] for r in evals], dtype=float))
    return arms


def _name(arm: tuple[str, bool]) -> str:
    cell, sdp = arm
    where = "reference loop" if cell == "ref" else f"cell {cell}"
    return f"{'SDP + PEBBLE' if sdp else 'PEBBLE'} ({where})"


def _seeds(arms: dict[tuple[str, bool], Arm], cell: str) -> str:
    done = [f"{'SDP + PEBBLE' if sdp else 'PEBBLE'} seeds {arms[(cell, sdp)].seeds}"
            for sdp in (True, False) if (cell, sdp) in arms]
    return ", ".join(done) if done else "not run yet"


def _p(p: float) -> str:
    """A p-value to 3 decimals, or to one significant digit below 0.001 (never "0.000");
    "-" where an arm has one seed (no test)."""
    if np.isnan(p):
        return "-"
    return f"{p:.3f}" if not p < 1e-3 else f"{p:.0e}"


def _fmt(values: list[float]) -> str:
    """mean ± the 95% half-width; one seed has no interval (its value alone)."""
    if len(values) < 2:
        return f"{np.mean(values):.1f} (one seed)"
    return f"{np.mean(values):.1f} ± {ci95(values):.1f}"


def table(arms: dict[tuple[str, bool], Arm]) -> list[str]:
    """The Markdown table: one row per comparison whose arms both have runs."""
    lines = ["| comparison | first arm | second arm | n | final, first | final, second | "
             "p (final) | learning AUC, first | learning AUC, second | p (AUC) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for first, second, question in COMPARISONS:
        a, b = arms.get(first), arms.get(second)
        if not a or not b:
            continue
        p_final = welch_test(a.finals(), b.finals()) if min(len(a.seeds), len(b.seeds)) > 1 else float("nan")
        p_auc = welch_test(a.aucs(), b.aucs()) if min(len(a.seeds), len(b.seeds)) > 1 else float("nan")
        lines.append(f"| {question} | {_name(first)} | {_name(second)} | "
                     f"{len(a.seeds)} / {len(b.seeds)} | {_fmt(a.finals())} | "
                     f"{_fmt(b.finals())} | {_p(p_final)} | {_fmt(a.aucs())} | "
                     f"{_fmt(b.aucs())} | {_p(p_auc)} |")
    return lines


def _mean_curve(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The arm's evaluation steps and mean score, over the steps every seed reached."""
    steps, curves = aligned_curves(arm.steps, arm.scores)
    return steps, curves.mean(0)


def figure(arms: dict[tuple[str, bool], Arm], path: Path) -> Path:
    """Every cell's curves on one page: each seed thin, the arm's mean thick, and behind
    every other cell's, cell A's two means dashed."""
    plt = pyplot()
    cells = [c for c in ("ref", *(c.name for c in CELLS)) if any((c, s) in arms for s in (True, False))]
    cols = min(4, max(len(cells), 1))
    rows = -(-len(cells) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False,
                             sharey=True)
    changes = {c.name: c.change for c in CELLS} | {"ref": "the reference loop itself"}
    for ax, cell in zip(axes.flat, cells, strict=False):
        for sdp, color in ((True, "tab:blue"), (False, "tab:orange")):
            arm = arms.get((cell, sdp))
            if not arm:
                continue
            for st, sc in zip(arm.steps, arm.scores, strict=True):
                ax.plot(st / 1000, sc, color=color, alpha=0.25, lw=0.8)
            steps, mean = _mean_curve(arm)
            ax.plot(steps / 1000, mean, color=color, lw=2,
                    label=f"{'SDP + PEBBLE' if sdp else 'PEBBLE'} (n={len(arm.seeds)})")
        if cell not in ("ref", "A"):  # cell A's means behind, the arms each cell is read against
            for sdp, color in ((True, "tab:blue"), (False, "tab:orange")):
                if ("A", sdp) in arms:
                    steps, mean = _mean_curve(arms[("A", sdp)])
                    ax.plot(steps / 1000, mean, color=color, lw=1, ls="--", alpha=0.7,
                            label=f"cell A's {'SDP + PEBBLE' if sdp else 'PEBBLE'}")
        ax.axvline(LEARNING_START / 1000, color="grey", lw=0.5, ls=":")
        ax.set_title(f"{'reference' if cell == 'ref' else 'cell ' + cell}: {changes[cell]}",
                     fontsize=8, wrap=True)
        ax.set_xlabel("env steps (k)")
        ax.legend(fontsize=7, loc="upper left")
    for ax in list(axes.flat)[len(cells):]:
        ax.axis("off")
    axes[0][0].set_ylabel("true return (5 episodes)")
    fig.suptitle("What carries SDP's gain: cartpole-swingup, 48 preferences", fontsize=10)
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", type=Path, default=None,
                        help="the reference loop's JSON lines (its --out file)")
    parser.add_argument("--results", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    arms = cell_arms(args.results)
    if args.reference is not None:
        if not args.reference.exists():
            sys.exit(f"{args.reference} does not exist; give the reference loop's --out file.")
        arms |= reference_arms(args.reference)
    if not arms:
        sys.exit(f"No finished run of any cell under {args.results}/gain_cell_*/runs yet.")
    command = "python experiments/gain_table.py" + (
        f" --reference {args.reference}" if args.reference is not None else "")
    lines = ["# What carries SDP's gain", "",
             f"Written by `{command}` from the cell studies' snapshots. Each cell is cell A "
             "with one change; the cells:", "",
             *[f"- **{c.name}**: {c.change} (`experiments/studies/gain_cell_{c.name.lower()}"
               f".yaml`; {_seeds(arms, c.name)})" for c in CELLS],
             "", "Final return and learning AUC (the 10 evaluations after the random steps): "
             "mean ± 1.96·std(ddof=0)/√n; p: Welch's test, one-sided (first arm > second).",
             "", *table(arms), "", "![every cell's curves](gain_cells.png)"]
    args.results.mkdir(parents=True, exist_ok=True)
    figure(arms, args.results / "gain_cells.png")
    out = args.results / "gain_cells.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)
    return out


if __name__ == "__main__":
    main()
