"""Tables in the paper's layout: mean ± 95% interval per arm, and SDP's p-values."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sdp_torchrl.analysis._runs import RunRecord
from sdp_torchrl.analysis._stats import (
    Alternative,
    auc,
    ci95,
    final_score,
    learning_auc,
    welch_test,
)
from sdp_torchrl.envs import get_task

Arm = tuple  # (method, feedback, sdp), plus the ablation variant for ablation runs

_TITLES = {"pebble": "PEBBLE", "rune": "RUNE", "surf": "SURF", "mrn": "MRN",
           "deep_tamer": "Deep TAMER", "sac": "SAC"}


def arm_title(arm: Arm) -> str:
    """``("pebble", "scalar", True)`` -> ``"SDP + R-PEBBLE"``; a variant is appended in
    brackets (``"SDP + PEBBLE [zero_init]"``)."""
    method, feedback, sdp = arm[:3]
    title = "R-PEBBLE" if (method, feedback) == ("pebble", "scalar") else _TITLES.get(method, method)
    title = f"SDP + {title}" if sdp else title
    return f"{title} [{arm[3]}]" if len(arm) > 3 else title


@dataclass(frozen=True)
class Comparison:
    """One table row: a baseline arm against its SDP arm on one task.

    ``final`` and ``auc`` hold ``(mean, ci95)`` per arm; ``p_*`` are Welch's tests of
    treatment > baseline (``greater``, the paper's tables) and the two-sided test.
    ``learning_auc`` is the AUC over the learning window alone (the evaluations after each
    run's random steps and exploration: :func:`~sdp_torchrl.analysis.learning_auc`), which
    is not a paper statistic. Meta-World scores are already success rates in %.
    """

    env_id: str
    baseline: Arm
    treatment: Arm
    n_baseline: int
    n_treatment: int
    final: dict[str, tuple[float, float]]
    auc: dict[str, tuple[float, float]]
    p_final: dict[str, float]
    p_auc: dict[str, float]
    learning_auc: dict[str, tuple[float, float]]
    p_learning_auc: dict[str, float]


def _stats(values: Sequence[float]) -> tuple[float, float]:
    return float(np.mean(values)), ci95(values)


def _p(treatment: Sequence[float], baseline: Sequence[float], alternative: Alternative) -> float:
    if len(treatment) < 2 or len(baseline) < 2:
        return float("nan")
    return welch_test(treatment, baseline, alternative)


def _arm_runs(runs: Sequence[RunRecord], env_id: str, arms: Sequence[Arm]
              ) -> tuple[list[tuple[Arm, list[RunRecord]]], int]:
    """Each arm's runs on ``env_id`` (an empty list where it has none), and the length of
    the shortest of their curves: cut to it, every AUC sums the same evaluations."""
    groups = [(arm, [r for r in runs if r.env_id == env_id and r.arm == arm]) for arm in arms]
    return groups, min((len(r.scores) for _, group in groups for r in group), default=0)


def compare(runs: Sequence[RunRecord], env_id: str, baseline: Arm, treatment: Arm) -> Comparison:
    """Final performance and AUC of two arms on ``env_id``, as the paper's tables compute them.

    Runs are cut to the shortest curve of the two arms, so AUCs sum the same evaluations.

    Raises:
        ValueError: if an arm has no run on ``env_id``.
    """
    arm_runs, length = _arm_runs(runs, env_id, (baseline, treatment))
    for arm, group in arm_runs:
        if not group:
            raise ValueError(f"No finished {arm_title(arm)} run on {env_id}; found arms "
                             f"{sorted({arm_title(r.arm) for r in runs if r.env_id == env_id})}.")
    (_, base_runs), (_, treatment_runs) = arm_runs
    groups = {"baseline": base_runs, "treatment": treatment_runs}
    finals = {k: [final_score(r.scores[:length]) for r in g] for k, g in groups.items()}
    aucs = {k: [auc(r.scores[:length]) for r in g] for k, g in groups.items()}
    window = {k: [learning_auc(r.steps[:length], r.scores[:length], r.learning_start)
                  for r in g] for k, g in groups.items()}
    return Comparison(
        env_id=env_id, baseline=baseline, treatment=treatment,
        n_baseline=len(groups["baseline"]), n_treatment=len(groups["treatment"]),
        final={k: _stats(v) for k, v in finals.items()},
        auc={k: _stats(v) for k, v in aucs.items()},
        p_final={alt: _p(finals["treatment"], finals["baseline"], alt)
                 for alt in ("greater", "two-sided")},
        p_auc={alt: _p(aucs["treatment"], aucs["baseline"], alt)
               for alt in ("greater", "two-sided")},
        learning_auc={k: _stats(v) for k, v in window.items()},
        p_learning_auc={alt: _p(window["treatment"], window["baseline"], alt)
                        for alt in ("greater", "two-sided")})


def arm_stats(runs: Sequence[RunRecord], env_id: str, arms: Sequence[Arm], what: str = "final"
              ) -> list[tuple[Arm, float, float, int]]:
    """``(arm, mean, 95% half-width, n)`` of each arm's final score or AUC on ``env_id``.

    Every run is cut to the shortest curve of the given arms, so their AUCs sum the same
    evaluations. Arms without a run on ``env_id`` are left out.

    Args:
        runs: the finished runs.
        env_id: the task.
        arms: the arms, in the order wanted.
        what: ``"final"`` or ``"auc"``.

    Raises:
        ValueError: if ``what`` is neither.
    """
    if what not in ("final", "auc"):
        raise ValueError(f"what must be 'final' or 'auc', not {what!r}.")
    groups, length = _arm_runs(runs, env_id, arms)
    groups = [(arm, group) for arm, group in groups if group]
    measure = final_score if what == "final" else auc
    return [(arm, *_stats([measure(r.scores[:length]) for r in group]), len(group))
            for arm, group in groups]


def _unit(env_id: str) -> str:
    return " %" if get_task(env_id).suite.name == "metaworld" else ""


def _fmt(stat: tuple[float, float], digits: int) -> str:
    return f"{stat[0]:.{digits}f} ± {stat[1]:.{digits}f}"


def to_markdown(rows: Sequence[Comparison], title: str = "") -> str:
    """The rows as a Markdown table; the p-value columns say which test they use."""
    lines = [f"## {title}", ""] if title else []
    lines += ["| task | baseline | final | AUC | SDP | final | AUC | n | p final (one-sided) "
              "| p AUC (one-sided) | p final (two-sided) | learning AUC | SDP learning AUC "
              "| p learning AUC (one-sided) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        unit = _unit(r.env_id)
        lines.append(
            f"| {r.env_id}{unit} | {arm_title(r.baseline)} | {_fmt(r.final['baseline'], 1)} | "
            f"{_fmt(r.auc['baseline'], 0)} | {arm_title(r.treatment)} | "
            f"{_fmt(r.final['treatment'], 1)} | {_fmt(r.auc['treatment'], 0)} | "
            f"{r.n_baseline}/{r.n_treatment} | {r.p_final['greater']:.3f} | "
            f"{r.p_auc['greater']:.3f} | {r.p_final['two-sided']:.3f} | "
            f"{_fmt(r.learning_auc['baseline'], 0)} | {_fmt(r.learning_auc['treatment'], 0)} | "
            f"{r.p_learning_auc['greater']:.3f} |")
    lines += ["", "Intervals: 1.96·std(ddof=0)/√n. p: Welch's t-test, one-sided (the "
              "right-hand arm > the left-hand one; SDP + X > X, as in the paper's tables); "
              "two-sided for reference. Learning AUC: the sum of the evaluations after the "
              "random steps and the exploration (not a paper statistic: before it both arms "
              "of a seed evaluate the same untrained actor)."]
    return "\n".join(lines) + "\n"


def to_latex(rows: Sequence[Comparison], caption: str = "", label: str = "") -> str:
    """The rows as a LaTeX ``tabular`` in the paper's layout (final and AUC, with p)."""
    out = [r"\begin{table}[h]", r"\centering", r"\begin{tabular}{llllll}", r"\toprule",
           r"Task & Method & Final & $p$ & AUC & $p$ \\", r"\midrule"]
    for r in rows:
        unit = r" (\%)" if _unit(r.env_id) else ""
        task = r.env_id.split(":", 1)[1] + unit
        out.append(f"{task} & {arm_title(r.baseline)} & ${r.final['baseline'][0]:.1f} \\pm "
                   f"{r.final['baseline'][1]:.1f}$ & & ${r.auc['baseline'][0]:.0f} \\pm "
                   f"{r.auc['baseline'][1]:.0f}$ & \\\\")
        out.append(f" & {arm_title(r.treatment)} & ${r.final['treatment'][0]:.1f} \\pm "
                   f"{r.final['treatment'][1]:.1f}$ & {r.p_final['greater']:.3f} & "
                   f"${r.auc['treatment'][0]:.0f} \\pm {r.auc['treatment'][1]:.0f}$ & "
                   f"{r.p_auc['greater']:.3f} \\\\")
    out += [r"\bottomrule", r"\end{tabular}",
            rf"\caption{{{caption} $p$: one-sided Welch's $t$-test (SDP $>$ baseline).}}"]
    if label:
        out.append(rf"\label{{{label}}}")
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"
