"""Typed configuration of a human-in-the-loop run, with the paper's presets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from sdp_torchrl.envs import get_task
from sdp_torchrl.utils import override_fields

Feedback = Literal["preference", "scalar"]


@dataclass(frozen=True)
class FeedbackConfig:
    """Everything the reward-model side of a run needs (``tab:reward_model_hyperparameters``).

    Attributes:
        feedback: ``"preference"`` (PEBBLE family, Bradley-Terry) or ``"scalar"``
            (R-PEBBLE, MSE on ratings).
        sdp: run SDP's two phases before the first feedback session.
        budget: total labels (skipped queries do not count).
        feedback_frequency: env steps between feedback sessions.
        queries_per_session: labels asked for per session.
        segment_length: steps per segment (the paper: 50).
        sampling: ``"uniform"``, ``"disagreement"`` or ``"entropy"``.
        candidate_multiplier: candidates drawn per query for the selector (BPref: 10).
        random_steps: uniform random actions at the start: SDP's sub-optimal data, and
            every baseline's seed steps (the paper's fairness rule).
        unsup_steps: PEBBLE's unsupervised state-entropy exploration steps.
        unsup_as_suboptimal: in SDP runs, the exploration transitions join the
            sub-optimal data (and stay out of the query pool).
        reward_epochs: maximum passes over the labels per session.
        reward_stop_accuracy: stop training early above this accuracy (BPref: 0.97).
        reward_lr: Adam learning rate of the reward model.
        reward_batch_size: labelled queries per reward-model step.
        num_members: ensemble size (PEBBLE: 3).
        hidden_sizes: reward-model hidden layers (4x128).
        pretrain_activation: output activation in SDP pre-training (tanh).
        feedback_activation: output activation in the feedback phase.
        pretrain_form: ``"per_transition"`` or ``"segment_sum"`` (see PretrainMSELoss).
        pretrain_max_epochs: upper bound of SDP pre-training epochs.
        agent_update_steps: length of SDP's agent update phase; None: the feedback
            frequency (the paper's choice).
        reset_updates: gradient steps after the critic reset.
        pool_episodes: episodes kept in the query pool (PEBBLE: 100).
        teacher: the scripted teacher preset (``oracle``, ``mistake``, ``noisy``, ``skip``,
            ``myopic``, ``equal``); ignored when a teacher object is given.
        scale: ``"paper"`` or ``"cpu"``.
        note: what is chosen rather than taken from the paper, and how a cpu preset is
            scaled down.
    """

    feedback: Feedback = "preference"
    sdp: bool = False
    budget: int = 100
    feedback_frequency: int = 20_000
    queries_per_session: int = 20
    segment_length: int = 50
    sampling: str = "uniform"
    candidate_multiplier: int = 10
    random_steps: int = 50_000
    unsup_steps: int = 9_000
    unsup_as_suboptimal: bool = True
    reward_epochs: int = 50
    reward_stop_accuracy: float = 0.97
    reward_lr: float = 3e-4
    reward_batch_size: int = 128
    num_members: int = 3
    hidden_sizes: tuple[int, ...] = (128, 128, 128, 128)
    pretrain_activation: str = "tanh"
    feedback_activation: str = "leaky_relu"
    pretrain_form: str = "per_transition"
    pretrain_max_epochs: int = 50
    agent_update_steps: int | None = None
    reset_updates: int = 100
    pool_episodes: int = 100
    teacher: str = "oracle"
    scale: str = "paper"
    note: str = ""

    def override(self, **changes: Any) -> FeedbackConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "feedback config", changes)


# tab:preference_learning_dmcontrol_final_performance (budgets) and
# tab:reward_model_hyperparameters (queries per session, exploration as sub-optimal).
_PREF_BUDGET = {"cartpole-swingup": 48, "walker-walk": 100, "cheetah-run": 200,
                "quadruped-walk": 500}
_PREF_UNSUP_NOT_SUBOPTIMAL = {"walker-walk", "cartpole-swingup", "quadruped-walk"}
# The paper gives no scalar budgets per task; its text says SDP matched SAC "using as little
# as 60 feedback queries", and its ablation budgets are 60, 100 and 200. Chosen: 100.
_SCALAR_BUDGET_CHOSEN = 100
_HUMAN = {"cartpole-swingup": (48, 8), "pendulum-swingup": (40, 10)}
_SDP_TANH_FEEDBACK = {"hammer", "drawer-open", "walker-walk"}


def feedback_preset(
    env_id: str,
    feedback: Feedback = "preference",
    *,
    sdp: bool = False,
    scale: str = "paper",
    human: bool = False,
) -> FeedbackConfig:
    """The reward-model schedule of one of the paper's DMControl rows.

    Args:
        env_id: a DMControl task id.
        feedback: ``"preference"`` or ``"scalar"``.
        sdp: SDP + the method (changes the feedback-phase output activation for
            walker-walk, and turns the SDP phases on).
        scale: ``"paper"`` (the tables) or ``"cpu"`` (a compressed schedule for 2 CPU cores;
            its ``note`` says how).
        human: the human-study schedule (``tab:SAC_hyperparams_human``).

    Examples:
        >>> feedback_preset("dmc:cartpole-swingup").budget
        48
    """
    task = get_task(env_id)
    name = task.short_name
    notes = []
    if task.suite.name != "dmc":
        raise ValueError(f"{env_id}: Meta-World presets are not written yet; pass the values "
                         "explicitly with FeedbackConfig(...).")
    if human:
        if name not in _HUMAN:
            raise ValueError(f"The human study ran on {sorted(_HUMAN)}, not {name}.")
        budget, per_session = _HUMAN[name]
        unsup_sub = False
    elif feedback == "preference":
        if name not in _PREF_BUDGET:
            raise ValueError(f"The paper has no preference row for {env_id}; its rows are "
                             f"{sorted(_PREF_BUDGET)}.")
        budget = _PREF_BUDGET[name]
        per_session = 8 if name == "cartpole-swingup" else 20
        unsup_sub = name not in _PREF_UNSUP_NOT_SUBOPTIMAL
    else:
        budget = _SCALAR_BUDGET_CHOSEN
        per_session = 20
        unsup_sub = True
        notes.append(f"budget {budget} is chosen (the paper gives no scalar budgets)")
    activation = "tanh" if sdp and name in _SDP_TANH_FEEDBACK and not human else "leaky_relu"
    cfg = FeedbackConfig(feedback=feedback, sdp=sdp, budget=budget,
                         queries_per_session=per_session, unsup_as_suboptimal=unsup_sub,
                         feedback_activation=activation, note="; ".join(notes))
    if scale == "paper":
        return cfg
    if scale != "cpu":
        raise ValueError(f"Unknown scale {scale!r}; choose 'paper' or 'cpu'.")
    notes.append(
        "cpu scale: feedback every 5000 env steps (paper 20000), 2000 unsupervised "
        "exploration steps (paper 9000), reward model 3x(4x128) as the paper; random steps "
        "(the sub-optimal data) 50000 as the paper; the SAC side follows the cpu SAC preset")
    return cfg.override(feedback_frequency=5_000, unsup_steps=2_000, scale="cpu",
                        note="; ".join(notes))
