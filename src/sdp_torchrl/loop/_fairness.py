"""The fairness rule: where each phase's transitions go, for SDP and for its baseline.

The paper compares SDP with a baseline that sees the same transitions (its random steps are
the baseline's seed steps); what differs is what is pseudo-labelled and what the teacher may
be asked about. This table is the one place that says so; the trainer reads it for every
phase, and ``tests/loop/test_fairness.py`` checks each phase's transitions land where it says.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Phase = Literal["random", "prior_data", "exploration", "agent_update", "warmup", "feedback"]
PHASES: tuple[str, ...] = ("random", "prior_data", "exploration", "agent_update", "warmup",
                           "feedback")


@dataclass(frozen=True)
class Destination:
    """Where a phase's transitions go. Every transition enters the agent buffer.

    Attributes:
        query_pool: whether the teacher may be asked about them (they enter ``D_RM``).
        prior: whether they are marked prior data: pseudo-labelled ``r_min`` in the agent
            buffer (``D_agent <- D_sub``) and the inputs of SDP's reward pre-training.
    """

    query_pool: bool
    prior: bool


_TO_POOL, _PRIOR_ONLY, _PRIOR_AND_POOL = (Destination(True, False), Destination(False, True),
                                          Destination(True, True))
_AGENT_ONLY = Destination(False, False)

#: (phase, arm) -> destination. ``sdp`` and ``baseline`` are the paper's runs;
#: ``baseline_online`` is the variant ``queries.baseline_pool="online"``: the baseline's
#: random steps and exploration stay in its agent buffer but out of its query pool, as SDP's
#: do (not a paper setting). ``prior_data`` is the transfer experiment's dataset of another
#: task, taking the random steps' place: its true rewards are the source task's, so no
#: teacher rates it in any arm. ``warmup`` (``schedule.warmup_steps``) is a baseline's
#: learning before its first session, in the place of SDP's agent update phase and, like
#: it, in the query pool (not a paper setting).
FAIRNESS: dict[tuple[str, str], Destination] = {
    ("random", "sdp"): _PRIOR_ONLY,
    ("random", "baseline"): _TO_POOL,
    ("prior_data", "sdp"): _PRIOR_ONLY,
    ("prior_data", "baseline"): _PRIOR_ONLY,
    ("exploration", "sdp"): _PRIOR_ONLY,
    ("exploration", "baseline"): _TO_POOL,
    ("agent_update", "sdp"): _TO_POOL,
    ("feedback", "sdp"): _TO_POOL,
    ("warmup", "baseline"): _TO_POOL,
    ("feedback", "baseline"): _TO_POOL,
    ("random", "baseline_online"): _AGENT_ONLY,
    ("prior_data", "baseline_online"): _PRIOR_ONLY,
    ("exploration", "baseline_online"): _AGENT_ONLY,
    ("warmup", "baseline_online"): _TO_POOL,
    ("feedback", "baseline_online"): _TO_POOL,
}
ARMS: tuple[str, ...] = ("sdp", "baseline", "baseline_online")


def destination(phase: Phase, *, sdp: bool, agent_update_phase: bool = True,
                exploration_as_suboptimal: bool = True,
                baseline_pool: str = "paper") -> Destination:
    """The table's entry for one phase and arm, with the two ablations that move it.

    Args:
        phase: one of :data:`PHASES`.
        sdp: the SDP arm (else the baseline).
        agent_update_phase: SDP's agent update phase runs. Without it nothing online fills
            the pool before the first session, so SDP's random steps enter the pool too.
        exploration_as_suboptimal: SDP treats the exploration phase's transitions as
            sub-optimal data (marked prior, pre-trained on; the default, as the paper's
            runs); False makes them ordinary steps, in the pool as the baseline's are.
        baseline_pool: ``"paper"`` or ``"online"`` (the ``baseline_online`` arm); SDP
            ignores it.

    Raises:
        ValueError: for an unknown phase or baseline pool, the agent update phase of a
            baseline, or the warm-up of SDP (each arm has only its own).
    """
    if phase not in PHASES:
        raise ValueError(f"Unknown phase {phase!r}; choose one of {PHASES}.")
    if baseline_pool not in ("paper", "online"):
        raise ValueError(f"Unknown baseline_pool {baseline_pool!r}; choose 'paper' or 'online'.")
    arm = "sdp" if sdp else "baseline" if baseline_pool == "paper" else "baseline_online"
    if (phase, arm) not in FAIRNESS:
        owner = "the baselines run" if sdp else "SDP runs"
        raise ValueError(f"The {'SDP' if sdp else 'baseline'} arm has no {phase!r} phase; "
                         f"only {owner} it.")
    out = FAIRNESS[(phase, arm)]
    if sdp and phase == "exploration" and not exploration_as_suboptimal:
        out = _TO_POOL
    if sdp and not agent_update_phase and out.prior and phase != "prior_data":
        out = _PRIOR_AND_POOL
    return out
