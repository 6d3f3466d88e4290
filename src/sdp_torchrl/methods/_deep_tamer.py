"""Deep TAMER (Warnell et al., 2018) as the paper adapts it: the scalar-feedback baseline.

The paper's adjustments (appendix "Deep TAMER"):

1. The teacher's real-valued scalar for a state-action pair is the Q-value of a fully
   trained SAC agent (:class:`QValueTeacher`), "representative of the return" as TAMER's
   human feedback is meant to be.
2. Feedback is per state-action pair, so Deep TAMER gets ``segment size x budget`` labels
   where the other baselines rate whole segments (:func:`deep_tamer_feedback`).
3. The reward model is fit by regression: the loop's ``RatingMSELoss`` on length-1
   segments is exactly that.
4. The actions are continuous, so a separate actor acts greedily on the learned reward
   (:class:`GreedyRewardAgent`): it maximises r̂(s, a) with no critic (γ = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.loop import FeedbackConfig, HumanInTheLoopTrainer
from sdp_torchrl.methods._greedy_agent import GreedyRewardAgent, greedy_agent
from sdp_torchrl.methods._q_value_teacher import (
    _TRAIN_HINT,
    QValueTeacher,
    _find_checkpoint,
    load_sac_agent,
)
from sdp_torchrl.utils import override_fields, resolve_device

__all__ = [
    "DeepTAMERConfig",
    "DeepTAMERTrainer",
    "GreedyRewardAgent",
    "QValueTeacher",
    "deep_tamer_feedback",
    "load_sac_agent",
]

# ------------------------------------------------------------------- feedback schedule
def deep_tamer_feedback(fb_cfg: FeedbackConfig, segment_size: int = 50) -> FeedbackConfig:
    """The feedback schedule of Deep TAMER from the other baselines' scalar schedule.

    Feedback is per state-action pair (segment length 1); to give Deep TAMER as much
    feedback as the baselines that rate ``segment_size``-step segments, its budget and its
    queries per session are ``segment_size`` times theirs (the paper's appendix). Deep
    TAMER has no unsupervised exploration (that is PEBBLE's component; the paper gives
    every baseline the sub-optimal data, i.e. the random steps, not PEBBLE's exploration),
    and the greedy actor cannot follow a state-only intrinsic reward anyway, so
    ``schedule.unsup_steps = 0``. The learning window (``schedule.learning_steps``) is kept,
    so its run is the exploration's steps shorter than the baselines'.

    Args:
        fb_cfg: the scalar schedule of the other baselines.
        segment_size: the segment length those baselines rate (the paper: 50).

    Returns:
        ``fb_cfg`` with ``queries.kind="scalar"``, ``queries.segment_length=1``,
        ``queries.budget`` and ``queries.per_session`` times ``segment_size``, and
        ``schedule.unsup_steps=0``.

    Examples:
        >>> from sdp_torchrl.loop import feedback_preset
        >>> fb = deep_tamer_feedback(feedback_preset("dmc:walker-walk", "scalar"))
        >>> fb.queries.segment_length, fb.queries.budget, fb.queries.per_session
        (1, 5000, 1000)
        >>> fb.schedule.unsup_steps
        0
    """
    if segment_size < 1:
        raise ValueError(f"segment_size must be >= 1, got {segment_size}.")
    queries = fb_cfg.queries
    return fb_cfg.override(
        queries={"kind": "scalar", "segment_length": 1, "budget": queries.budget * segment_size,
                 "per_session": queries.per_session * segment_size},
        schedule={"unsup_steps": 0})


# -------------------------------------------------------------------------- trainer
@dataclass(frozen=True)
class DeepTAMERConfig:
    """Deep TAMER's own options.

    Attributes:
        teacher_checkpoint: the SAC oracle whose Q-value teaches (a ``recipes/sac.py`` run
            folder); used when no ``teacher`` is passed to the trainer.
        segment_size: the other baselines' segment length, by which budget and queries per
            session are multiplied (:func:`deep_tamer_feedback`; the paper: 50).
    """

    teacher_checkpoint: str | None = None
    segment_size: int = 50

    def override(self, **changes: Any) -> DeepTAMERConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "Deep TAMER config", changes)


class DeepTAMERTrainer(HumanInTheLoopTrainer):
    """Deep TAMER on the shared loop: Q*-valued per-pair feedback and a greedy actor.

    Its agent is a :class:`GreedyRewardAgent` on the trainer's reward model, handed in as
    a part by :meth:`build`. The reward model is fit by the loop's rating regression; the
    feedback schedule is the caller's (the method registry applies
    :func:`deep_tamer_feedback`: segment length 1, ``segment_size`` x budget). PEBBLE's
    critic reset is a no-op and its reset updates are extra actor steps.

    Args:
        *args, **kwargs: as :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`; a ``teacher``
            given to :meth:`build` (e.g. a :class:`QValueTeacher`) is used as is.
        method_cfg: Deep TAMER's options; without a ``teacher``, :meth:`build` loads its
            ``teacher_checkpoint`` into a :class:`QValueTeacher` on the trainer env's specs and the
            trainer's device (from whatever device the oracle trained on).

    Raises:
        ValueError: if neither a teacher nor a ``teacher_checkpoint`` is given, if the
            schedule has unsupervised exploration steps, or is not scalar feedback.
        FileNotFoundError: if ``teacher_checkpoint`` holds no oracle checkpoint.
    """

    def __init__(self, *args: Any, method_cfg: DeepTAMERConfig | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method_cfg = method_cfg or DeepTAMERConfig()
        check_deep_tamer_feedback(self.cfg)

    @classmethod
    def build(cls, env_id: str, sac_cfg: SACConfig, fb_cfg: FeedbackConfig, *args: Any,
              method_cfg: DeepTAMERConfig | None = None, teacher: Any = None,
              device: str | torch.device | None = None, parts: dict[str, Any] | None = None,
              **kwargs: Any) -> DeepTAMERTrainer:
        """PEBBLE's parts with a :class:`GreedyRewardAgent` as the agent (and, without a
        ``teacher``, the :class:`QValueTeacher` of ``method_cfg.teacher_checkpoint``);
        arguments as :meth:`~sdp_torchrl.loop.HumanInTheLoopTrainer.build`."""
        method_cfg = method_cfg or DeepTAMERConfig()
        check_deep_tamer_feedback(fb_cfg)
        checkpoint = method_cfg.teacher_checkpoint
        if teacher is None:
            if checkpoint is None:
                raise ValueError(
                    "Deep TAMER's teacher is the Q-value of a trained SAC agent: pass "
                    "teacher=QValueTeacher(...) or DeepTAMERConfig(teacher_checkpoint=<run dir>); "
                    + _TRAIN_HINT.format(env_id="<task>"))
            _find_checkpoint(checkpoint)  # fail before any env is built
            # Built before build_parts seeds torch: a run's random stream after construction
            # is PEBBLE's.
            teacher = QValueTeacher(load_sac_agent(checkpoint, env_id=env_id,
                                                   device=resolve_device(device)))
        return super().build(env_id, sac_cfg, fb_cfg, *args, teacher=teacher, device=device,
                             parts={"make_agent": greedy_agent,
                                    **(parts or {})},
                             method_cfg=method_cfg, **kwargs)


def check_deep_tamer_feedback(fb_cfg: FeedbackConfig) -> None:
    """Deep TAMER takes scalar feedback and has no unsupervised exploration.

    Raises:
        ValueError: for preference feedback or ``schedule.unsup_steps > 0``.
    """
    if fb_cfg.queries.kind != "scalar":
        raise ValueError(f"Deep TAMER takes scalar feedback, not {fb_cfg.queries.kind!r}.")
    if fb_cfg.schedule.unsup_steps > 0:
        raise ValueError(
            f"Deep TAMER has no unsupervised exploration (got schedule.unsup_steps="
            f"{fb_cfg.schedule.unsup_steps}): its greedy actor cannot follow the "
            "state-entropy reward. Set fb.schedule.unsup_steps=0 (deep_tamer_feedback "
            "does).")
