"""The human study's statistics: SDP + PEBBLE against PEBBLE, and SDP by demographic group.

The main comparison (``fig:human_study_result``) gives final performance and AUC as
mean ± 95% interval over participants with the paper's Welch test, one-sided (SDP +
PEBBLE > PEBBLE), as its other tables, and a paired t-test beside it: each participant
labels both arms, so the per-participant differences are the natural unit.

The demographic breakdowns (``tab:AUC_demographics``, ``tab:cs_vs_non_cs``) compare SDP +
PEBBLE's AUC and final performance between two groups of participants, in the paper's
groups and row order: female vs male, age 18-30 (18-24 and 25-30 pooled) vs 50-70,
Bachelor's or higher vs high-school diploma, Non-CS vs CS (``cs_background``). Answers
outside both groups (e.g. ``non_binary``, ``31-49``) and "prefer not to say" are left out of
that breakdown and counted; so are participants without a survey.

Which test the demographic p-values are: regenerating them from the printed mean ± CI rows
(``welch_from_ci_rows`` with unequal sizes, ``tests/analysis/test_stats.py``) gives Welch's
t-test, **one-sided with H1: first row < second row** (``ttest_ind(first, second,
equal_var=False, alternative="less")``; Bachelor's vs high school prints 0.794 although
Bachelor's is the higher mean). The group sizes are not printed; we infer them as the
splits of the task's participants (cartpole 12, pendulum 7; every question's counts add up
to the paper's 16 people, so we assume everyone answered) that fit: cartpole female/male
6/6, age 10/2, education 10/2, Non-CS/CS 2/10; pendulum 3/4, 4/3, 5/2, 2/5. With them seven
of the ten printed values come out to the third digit, and the other three are near:
cartpole's Non-CS/CS gives 0.184 and 0.693 (printed 0.183 and 0.692), pendulum's CS final
0.233 (0.23 if the paper rounded to two digits there); no other split comes close on both
of a row's columns. Student's t-test reproduces two of the values at any split, the other
direction and the two-sided tests none. We use that test, labelled, and give the two-sided
p beside it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sdp_torchrl.analysis._human import PEBBLE_ARM, SDP_ARM, ParticipantRecord
from sdp_torchrl.analysis._stats import auc, ci95, final_score, paired_test, welch_test
from sdp_torchrl.analysis._tables import Comparison, compare
from sdp_torchrl.human import PREFER_NOT, cs_background


@dataclass(frozen=True)
class StudyComparison:
    """The main comparison on one task, with the per-participant values behind it.

    Attributes:
        env_id: the task.
        participants: the finished participants, in the order of the value tuples.
        unfinished: ``"p03: run_B (pebble)"`` for each participant left out as unfinished.
        row: the table row (``compare``: mean ± CI per arm, Welch one-sided and two-sided);
            None when no participant has finished.
        final: per arm (``"sdp_pebble"``, ``"pebble"``), each participant's final score.
        auc: per arm, each participant's AUC over the first ``evaluations`` evaluations.
        surveys: each participant's survey answers, or None.
        evaluations: the evaluations every AUC sums (all curves are cut to the shortest).
        p_paired_final: the paired t-test of SDP + PEBBLE > PEBBLE (``"greater"``) and the
            two-sided one, on the final scores.
        p_paired_auc: the same on the AUCs.
    """

    env_id: str
    participants: tuple[str, ...]
    unfinished: tuple[str, ...]
    row: Comparison | None
    final: dict[str, tuple[float, ...]]
    auc: dict[str, tuple[float, ...]]
    surveys: tuple[dict[str, Any] | None, ...]
    evaluations: int
    p_paired_final: dict[str, float]
    p_paired_auc: dict[str, float]

    @classmethod
    def empty(cls, env_id: str, unfinished: tuple[str, ...] = ()) -> StudyComparison:
        """A task on which no participant has finished (``row`` is None).

        Args:
            env_id: the task.
            unfinished: the participants left out, as in :attr:`unfinished`.
        """
        none: dict[str, tuple[float, ...]] = {SDP_ARM: (), PEBBLE_ARM: ()}
        return cls(env_id, (), unfinished, None, none, dict(none), (), 0, {}, {})


def _one_task(env_id: str, records: Sequence[ParticipantRecord]) -> StudyComparison:
    done = [r for r in records if r.finished]
    unfinished = tuple(f"{r.participant}: {', '.join(r.unfinished_runs)}"
                       for r in records if not r.finished)
    if not done:
        return StudyComparison.empty(env_id, unfinished)
    arms = {(r.pebble_run.arm, r.sdp_run.arm) for r in done}
    if len(arms) > 1:
        raise ValueError(f"The {env_id} study mixes arms {sorted(arms, key=str)}: its runs do "
                         "not all come from recipes/human_study.py's pebble runs; move the "
                         "odd participant folders out of the study root.")
    (baseline, treatment), = arms
    row = compare([run for r in done for run in (r.sdp_run, r.pebble_run)], env_id,
                  baseline, treatment)
    # The same cut as compare's, so that the paired test sees the table's values.
    length = min(len(run.scores) for r in done for run in (r.sdp_run, r.pebble_run))
    runs = {SDP_ARM: [r.sdp_run for r in done], PEBBLE_ARM: [r.pebble_run for r in done]}
    finals = {a: tuple(final_score(x.scores[:length]) for x in v) for a, v in runs.items()}
    aucs = {a: tuple(auc(x.scores[:length]) for x in v) for a, v in runs.items()}

    def paired(values: dict[str, tuple[float, ...]]) -> dict[str, float]:
        return {alt: paired_test(values[SDP_ARM], values[PEBBLE_ARM], alt)
                for alt in ("greater", "two-sided")}

    return StudyComparison(
        env_id=env_id, participants=tuple(r.participant for r in done), unfinished=unfinished,
        row=row, final=finals, auc=aucs, surveys=tuple(r.survey for r in done),
        evaluations=length, p_paired_final=paired(finals), p_paired_auc=paired(aucs))


def compare_study(records: Sequence[ParticipantRecord]) -> list[StudyComparison]:
    """The main comparison per task over its finished participants.

    Unfinished participants are left out with a warning that lists them, and each
    comparison names them (the tables print them).

    Args:
        records: :func:`load_study`'s records.

    Raises:
        ValueError: a task's participants' runs are not all the same two arms.

    Examples:
        >>> compare_study([])
        []
    """
    pending = [f"{r.participant} on {r.env_id}: {', '.join(r.unfinished_runs)}"
               for r in records if not r.finished]
    if pending:
        warnings.warn("Leaving out unfinished human-study runs: " + "; ".join(pending),
                      stacklevel=2)
    return [_one_task(env_id, [r for r in records if r.env_id == env_id])
            for env_id in sorted({r.env_id for r in records})]


@dataclass(frozen=True)
class _Demographic:
    """One breakdown: the survey field, the paper's two groups in its row order, and the
    answer -> group map (None: an answer in neither group)."""

    name: str
    field: str
    groups: tuple[str, str]
    group_of: Callable[[str], str | None]


_BACHELORS_OR_HIGHER = {"bachelors", "masters", "doctorate"}
DEMOGRAPHICS = (
    _Demographic("gender", "gender", ("Female", "Male"),
                 {"female": "Female", "male": "Male"}.get),
    # The paper's tables pool its 18-24 and 25-30 bins.
    _Demographic("age", "age_range", ("Age 18-30", "Age 50-70"),
                 {"18-24": "Age 18-30", "25-30": "Age 18-30", "50-70": "Age 50-70"}.get),
    _Demographic("education", "education", ("Bachelors or higher", "High school diploma"),
                 lambda v: ("Bachelors or higher" if v in _BACHELORS_OR_HIGHER
                            else "High school diploma" if v == "high_school" else None)),
    _Demographic("cs_background", "expertise", ("Non-CS", "CS"),
                 lambda v: cs_background({"expertise": v})),
)


@dataclass(frozen=True)
class GroupStats:
    """SDP + PEBBLE's values in one demographic group.

    Attributes:
        label: the group (``"Female"``, ``"Age 18-30"``, ...).
        participants: the group's participants.
        auc: ``(mean, ci95)`` of their AUCs (NaN for an empty group).
        final: ``(mean, ci95)`` of their final scores.
    """

    label: str
    participants: tuple[str, ...]
    auc: tuple[float, float]
    final: tuple[float, float]

    @property
    def n(self) -> int:
        """The group's size."""
        return len(self.participants)


@dataclass(frozen=True)
class Breakdown:
    """SDP + PEBBLE in two demographic groups on one task (a row pair of the paper's tables).

    Attributes:
        env_id: the task.
        demographic: ``"gender"``, ``"age"``, ``"education"`` or ``"cs_background"``.
        first: the paper's first row (``Female``, ``Age 18-30``, ``Bachelors or higher``,
            ``Non-CS``).
        second: its second row.
        p_auc: Welch's test of first < second (``"less"``, the paper's) and the two-sided
            one, on the AUCs; empty when a group has fewer than 2 participants.
        p_final: the same on the final scores.
        prefer_not: participants who answered "prefer not to say" (left out).
        outside: participants whose answer is in neither group (left out).
        no_survey: participants without a survey (left out).
    """

    env_id: str
    demographic: str
    first: GroupStats
    second: GroupStats
    p_auc: dict[str, float]
    p_final: dict[str, float]
    prefer_not: int
    outside: int
    no_survey: int


def _group_stats(label: str, members: list[int], comparison: StudyComparison) -> GroupStats:
    def stat(values: tuple[float, ...]) -> tuple[float, float]:
        chosen = [values[i] for i in members]
        return (float(np.mean(chosen)), ci95(chosen)) if chosen else (math.nan, math.nan)

    return GroupStats(label, tuple(comparison.participants[i] for i in members),
                      stat(comparison.auc[SDP_ARM]), stat(comparison.final[SDP_ARM]))


def demographic_breakdowns(comparison: StudyComparison) -> list[Breakdown]:
    """SDP + PEBBLE's AUC and final score by gender, age, education and CS background.

    Args:
        comparison: one task's :func:`compare_study` result (its finished participants).

    Examples:
        >>> rows = demographic_breakdowns(StudyComparison.empty("dmc:pendulum-swingup"))
        >>> [(b.demographic, b.first.label, b.second.label, b.first.n) for b in rows][0]
        ('gender', 'Female', 'Male', 0)
    """
    out = []
    for demo in DEMOGRAPHICS:
        members: dict[str, list[int]] = {g: [] for g in demo.groups}
        prefer_not = outside = no_survey = 0
        for i, survey in enumerate(comparison.surveys):
            answer = None if survey is None else survey[demo.field]
            group = None if answer in (None, PREFER_NOT) else demo.group_of(answer)
            if survey is None:
                no_survey += 1
            elif answer == PREFER_NOT:
                prefer_not += 1
            elif group is None:
                outside += 1
            else:
                members[group].append(i)
        first, second = (_group_stats(g, members[g], comparison) for g in demo.groups)
        p_auc, p_final = {}, {}
        if first.n >= 2 and second.n >= 2:
            for p, values in ((p_auc, comparison.auc[SDP_ARM]),
                              (p_final, comparison.final[SDP_ARM])):
                a = [values[i] for i in members[first.label]]
                b = [values[i] for i in members[second.label]]
                p.update({alt: welch_test(a, b, alt) for alt in ("less", "two-sided")})
        out.append(Breakdown(comparison.env_id, demo.name, first, second, p_auc, p_final,
                             prefer_not, outside, no_survey))
    return out
