"""The human study's tables and figures, from its participant folders.

    python experiments/human_study_report.py --study-root runs/human_study --out results/studies/human_study

The study (sec:human_feedback_experiments): each participant labels an SDP + PEBBLE run and
a PEBBLE run of one task, in an order drawn per participant. The paper had 12 participants
on cartpole-swingup (48 preferences, 8 a session) and 7 on pendulum-swingup (40, 10 a
session). One command per participant (the pseudonyms are chosen; any will do):

    python recipes/human_study.py participant=c01 env_id=dmc:cartpole-swingup   # c01 ... c12
    python recipes/human_study.py participant=q01 env_id=dmc:pendulum-swingup    # q01 ... q07

A person who takes part in both tasks needs a study folder per task
(``study_dir=runs/human_study/<pseudonym>_pendulum``): a folder holds one study.

The budgets come from the ``human`` preset (``feedback_preset(..., human=True)``), and both
fit the schedule. At ``scale=paper`` the SDP run's first session is at 79k env steps (50k
random, 9k exploration, 20k agent update) and one follows every 20k, so pendulum's 4
sessions end at 139k and cartpole's 6 at 179k of 300k; PEBBLE's start at 59k. At
``scale=cpu`` (the human config's default: sessions every 5k, 2k exploration) SDP's run
from 57k to 72k (pendulum) and 82k (cartpole) of 100k. The remaining sessions leave room for
skipped queries, which do not count. The labels each run got are in the per-participant
table.

Writes ``<out>/human_study.md`` (the main comparison with Welch's and the paired test, one
row per participant, the demographic breakdowns), ``human_study.tex``, and per task a
learning-curve plot over participants and a plot of each participant's pair of runs.
Unfinished participants are left out with a warning, and the tables name them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sdp_torchrl.analysis import (
    breakdown_latex,
    breakdown_markdown,
    compare_study,
    comparison_markdown,
    demographic_breakdowns,
    load_study,
    participants_markdown,
    plot_curves,
    plot_paired,
    to_latex,
)

ROOT = Path(__file__).resolve().parents[1]

# sec:human_feedback_experiments: participants per task, for the header's "n of the paper's".
PAPER_PARTICIPANTS = {"dmc:cartpole-swingup": 12, "dmc:pendulum-swingup": 7}


def main(argv: list[str] | None = None) -> list:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--study-root", type=Path, default=ROOT / "runs" / "human_study",
                        help="the folder holding one folder per participant")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "studies" / "human_study")
    args = parser.parse_args(argv)
    records = load_study(args.study_root)
    if not records:
        sys.exit(f"No participant under {args.study_root}; run one first: python "
                 "recipes/human_study.py participant=p01 env_id=dmc:cartpole-swingup")
    comparisons = compare_study(records)
    breakdowns = [b for c in comparisons for b in demographic_breakdowns(c)]
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python experiments/human_study_report.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    counts = ", ".join(f"{c.env_id}: {len(c.participants)} finished of the paper's "
                       f"{PAPER_PARTICIPANTS.get(c.env_id, '?')}" for c in comparisons)
    md = (f"# Human study: SDP + PEBBLE vs PEBBLE\n\nCommand: `{command}`  \n"
          f"Study root: `{args.study_root}` ({counts})\n\n"
          f"## Main comparison (fig:human_study_result)\n\n{comparison_markdown(comparisons)}\n"
          f"## Participants\n\n{participants_markdown(records)}\n"
          "## SDP + PEBBLE by demographic (tab:AUC_demographics, tab:cs_vs_non_cs)\n\n"
          f"{breakdown_markdown(breakdowns)}")
    (args.out / "human_study.md").write_text(md)
    rows = [c.row for c in comparisons if c.row is not None]
    (args.out / "human_study.tex").write_text(
        to_latex(rows, caption="Human study, over participants.", label="tab:human_study")
        + "\n" + breakdown_latex(breakdowns, caption="Human study by demographic.",
                                 label="tab:human_study_demographics"))
    for c in comparisons:
        if c.row is None:
            continue
        stem = args.out / f"human_study_{c.env_id.replace(':', '_')}"
        done = [r for r in records if r.env_id == c.env_id and r.finished]
        plot_curves([run for r in done for run in (r.sdp_run, r.pebble_run)], c.env_id,
                    [c.row.baseline, c.row.treatment], f"{stem}_curves.png",
                    title=f"{c.env_id}: human teachers")
        plot_paired(c, f"{stem}_paired.png")
    print(md)
    return comparisons


if __name__ == "__main__":
    main()
