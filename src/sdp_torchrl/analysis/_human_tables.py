"""The human study's tables in Markdown and LaTeX: the main comparison, one row per
participant, and the demographic breakdowns (``_human_stats`` computes them); every p
column names its test."""

from __future__ import annotations

import math
from collections.abc import Sequence

from sdp_torchrl.analysis._human import PEBBLE_ARM, SDP_ARM, ParticipantRecord
from sdp_torchrl.analysis._human_stats import Breakdown, GroupStats, StudyComparison
from sdp_torchrl.analysis._tables import _fmt


def _p(value: float | None) -> str:
    return "n < 2" if value is None or math.isnan(value) else f"{value:.3f}"


def _group(group: GroupStats, what: str, digits: int) -> str:
    """mean ± CI; the mean alone for one participant (the interval formula gives 0 there)."""
    stat = getattr(group, what)
    if group.n == 0:
        return "–"
    return f"{stat[0]:.{digits}f}" if group.n == 1 else _fmt(stat, digits)


def _labels(value: int | None) -> str:
    return "–" if value is None else str(value)


def comparison_markdown(comparisons: Sequence[StudyComparison]) -> str:
    """The main comparison as a Markdown table; every p column names its test.

    Args:
        comparisons: :func:`compare_study`'s rows, one per task.

    Examples:
        >>> empty = StudyComparison.empty("dmc:pendulum-swingup", ("p01: run_B (pebble)",))
        >>> comparison_markdown([empty]).splitlines()[2].endswith("| p01: run_B (pebble) |")
        True
    """
    lines = ["| task | n | evals | PEBBLE final | SDP + PEBBLE final | p final: Welch | "
             "p final: paired | PEBBLE AUC | SDP + PEBBLE AUC | p AUC: Welch | p AUC: paired "
             "| two-sided p (Welch / paired): final; AUC | left out (unfinished) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in comparisons:
        left = "; ".join(c.unfinished) or "none"
        if c.row is None:
            lines.append(f"| {c.env_id} | 0 | – | – | – | – | – | – | – | – | – | – | {left} |")
            continue
        r, pf, pa = c.row, c.p_paired_final, c.p_paired_auc
        lines.append(
            f"| {c.env_id} | {len(c.participants)} | {c.evaluations} | "
            f"{_fmt(r.final['baseline'], 1)} | {_fmt(r.final['treatment'], 1)} | "
            f"{_p(r.p_final['greater'])} | {_p(pf['greater'])} | {_fmt(r.auc['baseline'], 0)} | "
            f"{_fmt(r.auc['treatment'], 0)} | {_p(r.p_auc['greater'])} | {_p(pa['greater'])} | "
            f"{_p(r.p_final['two-sided'])} / {_p(pf['two-sided'])}; "
            f"{_p(r.p_auc['two-sided'])} / {_p(pa['two-sided'])} | {left} |")
    lines += ["", "One participant labels both arms. Intervals: 1.96·std(ddof=0)/√n over "
              "participants. p Welch: Welch's t-test, one-sided (SDP + PEBBLE > PEBBLE), the "
              "test of the paper's tables. p paired: paired t-test (scipy's ttest_rel) on the "
              "per-participant differences, one-sided. AUC sums the first `evals` evaluations "
              "of every run. Unfinished participants are left out of every number."]
    return "\n".join(lines) + "\n"


def participants_markdown(records: Sequence[ParticipantRecord]) -> str:
    """One row per participant: order, labels, final score and AUC of both arms, survey.

    Args:
        records: :func:`load_study`'s records, finished or not.
    """
    lines = ["| participant | task | run_A, run_B | finished | labels SDP / PEBBLE | "
             "final SDP / PEBBLE | AUC SDP / PEBBLE | survey |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        status = "yes" if r.finished else "no: " + ", ".join(r.unfinished_runs)
        lines.append(
            f"| {r.participant} | {r.env_id} | {', '.join(r.order)} | {status} | "
            f"{_labels(r.labels[SDP_ARM])} / {_labels(r.labels[PEBBLE_ARM])} | "
            f"{r.sdp_final:.1f} / {r.pebble_final:.1f} | {r.sdp_auc:.0f} / {r.pebble_auc:.0f} "
            f"| {'yes' if r.survey is not None else 'no'} |")
    lines += ["", "AUC here sums each run's whole curve; the tables cut every run of a task "
              "to the shortest."]
    return "\n".join(lines) + "\n"


def breakdown_markdown(breakdowns: Sequence[Breakdown]) -> str:
    """The demographic breakdowns as a Markdown table in the paper's layout.

    Args:
        breakdowns: :func:`demographic_breakdowns`' rows, of one task or several.

    Examples:
        >>> from sdp_torchrl.analysis import demographic_breakdowns
        >>> rows = demographic_breakdowns(StudyComparison.empty("dmc:pendulum-swingup"))
        >>> breakdown_markdown(rows).splitlines()[3]
        '|  |  | Male | 0 | – | – |  |  |  |  |'
    """
    lines = ["| task | demographic | group | n | SDP + PEBBLE AUC | SDP + PEBBLE final | "
             "p AUC: Welch, first < second | p final: Welch, first < second | "
             "two-sided p: AUC; final | left out |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for b in breakdowns:
        left = (f"prefer not to say: {b.prefer_not}; other answers: {b.outside}; "
                f"no survey: {b.no_survey}")
        for group, first in ((b.first, True), (b.second, False)):
            p = ((_p(b.p_auc.get("less")), _p(b.p_final.get("less")),
                  f"{_p(b.p_auc.get('two-sided'))}; {_p(b.p_final.get('two-sided'))}", left)
                 if first else ("", "", "", ""))
            lines.append(f"| {b.env_id if first else ''} | {b.demographic if first else ''} | "
                         f"{group.label} | {group.n} | {_group(group, 'auc', 0)} | "
                         f"{_group(group, 'final', 1)} | {' | '.join(p)} |")
    lines += ["", "SDP + PEBBLE only. p: Welch's t-test, one-sided with H1: first group's mean "
              "< second group's, the test that regenerates the paper's p-values in "
              "tab:AUC_demographics and tab:cs_vs_non_cs (its row order: Female, Age 18-30, "
              "Bachelors or higher, Non-CS first); two-sided for reference. No test when a "
              "group has n < 2. Age 18-30 pools 18-24 and 25-30, as the paper does; "
              "answers outside both groups, \"prefer not to say\" and missing surveys are "
              "left out and counted."]
    return "\n".join(lines) + "\n"


def breakdown_latex(breakdowns: Sequence[Breakdown], caption: str = "", label: str = "") -> str:
    """The demographic breakdowns as a LaTeX ``tabular`` (tab:AUC_demographics' layout,
    with final performance as tab:cs_vs_non_cs adds it).

    Args:
        breakdowns: :func:`demographic_breakdowns`' rows.
        caption: the caption's start; the test used is appended.
        label: the ``\\label``, if any.
    """
    out = [r"\begin{table}[h]", r"\centering", r"\begin{tabular}{lllllll}", r"\toprule",
           r"Task & Demographic & $n$ & AUC & $p$ & Final & $p$ \\", r"\midrule"]
    for b in breakdowns:
        task = b.env_id.split(":", 1)[1]
        for group, first in ((b.first, True), (b.second, False)):
            auc_s, fin_s = (_group(group, what, digits).replace("±", r"$\pm$")
                            for what, digits in (("auc", 0), ("final", 1)))
            # "n < 2" in math mode: a bare < is another glyph in LaTeX's default text font.
            p_auc, p_fin = ((_p(d.get("less")).replace("n < 2", "$n < 2$") if first else "")
                            for d in (b.p_auc, b.p_final))
            out.append(f"{task if first else ''} & {group.label} & {group.n} & "
                       f"{auc_s} & {p_auc} & {fin_s} & {p_fin} \\\\")
    out += [r"\bottomrule", r"\end{tabular}",
            rf"\caption{{{caption} SDP + PEBBLE only. $p$: one-sided Welch's $t$-test, first "
            r"row $<$ second row, as the paper's demographic tables.}"]
    if label:
        out.append(rf"\label{{{label}}}")
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"
