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
        sdp_pretrain: SDP phase 1, reward pre-training (False: the "agent update only"
            ablation of ``fig:sensitivity_ablation_plots``; the model keeps its random
            initialisation and the prior rows keep their ``r_min`` pseudo-label until the
            first feedback session relabels them).
        sdp_agent_update: SDP phase 2, the agent update phase (False: the "pre-training
            only" ablation). Without it nothing would fill the query pool before the first
            session, so the sub-optimal data enter the pool as in the baselines, and the
            first session is followed by PEBBLE's critic reset.
        pretrain_init: how phase 1 initialises the reward model: ``"pretrain"`` (regression
            on the pseudo-labelled data) or ``"zero"`` (every weight and bias set to 0 in
            its place, ``sec:zero_weight_study``; outputs are then 0 = ``r_min``).
        suboptimal_source: the inputs of phase 1: ``"random"`` (the sub-optimal
            transitions) or ``"fake"`` (as many N(0, 1) observations and actions,
            ``sec:fake_input_study``). The agent buffer always gets the true sub-optimal
            transitions: the paper kept the agent update phase as is.
        relabel_prior: relabel the prior rows of the agent buffer with each new reward
            model (False: they stay at ``r_min`` in every relabel, the no-relabel ablation of
            ``sec:effect_relabel_replay_buffer``). With both SDP phases off this is the
            Yu et al. (2022) baseline of ``sec:sdp_component_studies``: the prior data sit in
            the agent buffer at ``r_min``, then PEBBLE runs unchanged.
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
        learning_steps: env steps after the random steps and the exploration phase (SDP's
            agent update phase and the feedback phase, or the baseline's feedback phase);
            the run is then ``random_steps + unsup_steps + learning_steps`` long, so a
            change of the data amount or of the exploration length leaves the learning
            window as it is. None: the run length is the SAC preset's ``total_steps``.
        reward_epochs: maximum passes over the labels per session.
        reward_stop_accuracy: stop training early above this accuracy (BPref: 0.97).
        reward_lr: Adam learning rate of the reward model.
        reward_batch_size: labelled queries per reward-model step (per ensemble member:
            each member draws its own batch).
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
    sdp_pretrain: bool = True
    sdp_agent_update: bool = True
    pretrain_init: str = "pretrain"
    suboptimal_source: str = "random"
    relabel_prior: bool = True
    budget: int = 100
    feedback_frequency: int = 20_000
    queries_per_session: int = 20
    segment_length: int = 50
    sampling: str = "uniform"
    candidate_multiplier: int = 10
    random_steps: int = 50_000
    unsup_steps: int = 9_000
    unsup_as_suboptimal: bool = True
    learning_steps: int | None = None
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

    def __post_init__(self) -> None:
        if self.learning_steps is not None and int(self.learning_steps) <= 0:
            raise ValueError(f"learning_steps must be a positive number of env steps (or None "
                             f"for the SAC preset's run length), not {self.learning_steps!r}.")
        if self.pretrain_init not in ("pretrain", "zero"):
            raise ValueError(f"pretrain_init must be 'pretrain' or 'zero', not {self.pretrain_init!r}.")
        if self.suboptimal_source not in ("random", "fake"):
            raise ValueError(f"suboptimal_source must be 'random' or 'fake', not "
                             f"{self.suboptimal_source!r}.")
        ablated = [name for name, full in (
            ("sdp_pretrain", self.sdp_pretrain), ("sdp_agent_update", self.sdp_agent_update),
            ("pretrain_init", self.pretrain_init == "pretrain"),
            ("suboptimal_source", self.suboptimal_source == "random"),
            ("relabel_prior", self.relabel_prior)) if not full]
        if ablated and not self.sdp:
            raise ValueError(f"{ablated} ablate SDP's phases and act only with sdp=true; a "
                             "baseline (sdp=false) has no prior data to ablate.")
        if not self.sdp_pretrain and (self.pretrain_init != "pretrain"
                                      or self.suboptimal_source != "random"):
            raise ValueError("pretrain_init and suboptimal_source change the pre-training "
                             "phase; they need sdp_pretrain=true.")
        if self.pretrain_init == "zero" and self.suboptimal_source != "random":
            raise ValueError("pretrain_init='zero' reads no data, so suboptimal_source="
                             f"{self.suboptimal_source!r} would change nothing.")
        if self.sdp and not self.sdp_pretrain and not self.sdp_agent_update and self.relabel_prior:
            raise ValueError("Neither SDP phase with the prior data relabelled is the baseline: "
                             "use sdp=false; with relabel_prior=false it is the Yu et al. "
                             "(2022) baseline.")

    def run_length(self, default: int) -> int:
        """Env steps of the whole run: random + exploration + ``learning_steps``, or
        ``default`` (the SAC preset's ``total_steps``) when ``learning_steps`` is None."""
        if self.learning_steps is None:
            return int(default)
        return int(self.random_steps) + int(self.unsup_steps) + int(self.learning_steps)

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


@dataclass(frozen=True)
class _MetaWorldRow:
    budget: int
    feedback_frequency: int
    queries_per_session: int
    reward_epochs: int


# Meta-World rows. Budgets: tab:preference_learning_metaworld_final_performance, and for
# door-open the "Feedback Budgets in Ablations" row of tab:reward_model_hyperparameters
# (door-open is the transfer target). Frequency, queries per session and epochs:
# tab:reward_model_hyperparameters. Door-open is in neither frequency row: see _MW_CHOSEN.
_METAWORLD = {
    "hammer": _MetaWorldRow(7_500, 5_000, 50, 50),
    "door-unlock": _MetaWorldRow(500, 10_000, 20, 50),
    "door-lock": _MetaWorldRow(500, 10_000, 20, 50),
    "drawer-open": _MetaWorldRow(1_000, 5_000, 50, 50),
    "window-open": _MetaWorldRow(200, 10_000, 20, 200),
    "door-open": _MetaWorldRow(2_000, 5_000, 20, 50),
}
_MW_CHOSEN = {
    "door-open": "door-open's feedback frequency 5000 is chosen (the paper gives none; at "
                 "10000, only ~94 of the 100 sessions its 2000-label budget needs would fit in "
                 "the 1M-step run); its 20 queries per session are the table's 'others' row",
}
# The transfer experiment (sec:Transfer_exp) gives no budgets for its targets. Chosen: the
# same robot's budget elsewhere in the paper (walker-walk's main row; quadruped-walk's 500
# for quadruped-run). door-open's comes from _METAWORLD.
_TRANSFER_BUDGET_CHOSEN = {"walker-walk": 100, "quadruped-run": 500}
# cpu scale: Meta-World feedback every 1/5 of the paper's interval, so the paper's budgets
# are spent within the cpu SAC preset's 200k steps (paper 0.5M-1M).
_MW_CPU_FREQUENCY_DIVISOR = 5
# cpu scale, DMControl: the learning window after the random steps and the exploration.
_CPU_LEARNING_STEPS = 100_000


def feedback_preset(
    env_id: str,
    feedback: Feedback = "preference",
    *,
    sdp: bool = False,
    scale: str = "paper",
    human: bool = False,
    transfer: bool = False,
) -> FeedbackConfig:
    """The reward-model schedule of one of the paper's rows (DMControl or Meta-World).

    Meta-World rows use disagreement sampling and count the unsupervised exploration as
    sub-optimal data (``tab:reward_model_hyperparameters``: "True (others)"); segments stay
    50 steps long, as the paper kept segment sizes equal across the two suites.

    Args:
        env_id: a task id (``"dmc:<task>"`` or ``"metaworld:<task>"``).
        feedback: ``"preference"`` or ``"scalar"`` (Meta-World: preference only, as in the
            paper).
        sdp: SDP + the method (changes the feedback-phase output activation to tanh for
            walker-walk, hammer and drawer-open, and turns the SDP phases on).
        scale: ``"paper"`` (the tables) or ``"cpu"`` (a compressed schedule for 2 CPU cores;
            its ``note`` says how).
        human: the human-study schedule (``tab:SAC_hyperparams_human``).
        transfer: the schedule of a transfer-experiment target (``sec:Transfer_exp``):
            dmc:walker-walk, dmc:quadruped-run or metaworld:door-open. Their budgets are
            chosen (the note says so); quadruped-run has a preset only with this flag.

    Examples:
        >>> feedback_preset("dmc:cartpole-swingup").budget
        48
        >>> feedback_preset("metaworld:hammer", sdp=True).feedback_activation
        'tanh'
    """
    task = get_task(env_id)
    name = task.short_name
    notes = []
    if human and transfer:
        raise ValueError("human=True and transfer=True are different experiments; pick one.")
    if task.suite.name == "metaworld":
        return _metaworld_preset(env_id, feedback, sdp=sdp, scale=scale, human=human,
                                 transfer=transfer)
    if human:
        if name not in _HUMAN:
            raise ValueError(f"The human study ran on {sorted(_HUMAN)}, not {name}.")
        budget, per_session = _HUMAN[name]
        unsup_sub = False
    elif feedback == "preference":
        if transfer:
            if name not in _TRANSFER_BUDGET_CHOSEN:
                raise ValueError(f"The transfer targets are {sorted(_TRANSFER_BUDGET_CHOSEN)} "
                                 f"and metaworld:door-open, not {env_id}.")
            budget = _TRANSFER_BUDGET_CHOSEN[name]
            notes.append(f"transfer budget {budget} is chosen (sec:Transfer_exp gives none)")
        elif name not in _PREF_BUDGET:
            raise ValueError(f"The paper has no preference row for {env_id}; its rows are "
                             f"{sorted(_PREF_BUDGET)}.")
        else:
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
    changes: dict[str, Any] = {"feedback_frequency": 5_000, "unsup_steps": 2_000,
                               "learning_steps": _CPU_LEARNING_STEPS, "scale": "cpu"}
    text = ("cpu scale: 100k learning steps after the 50000 random steps (the sub-optimal "
            "data, as the paper) and the exploration (paper: 1M or 500k steps in all); "
            "feedback every 5000 env steps, 5% of the learning window (paper 20000 of "
            "about 450k); 2000 unsupervised exploration steps (paper 9000); reward model "
            "3x(4x128) as the paper; the SAC side follows the cpu SAC preset")
    if name == "cartpole-swingup" and not human and feedback == "preference":
        # results/effect_bisection.md: the loop that showed SDP's effect on cartpole at this
        # scale used a tanh output in every phase and no exploration phase. Preferences
        # only: scalar ratings (Deep TAMER's Q* ratings reach ~100) need an unbounded output.
        changes.update(unsup_steps=0, feedback_activation="tanh")
        text += ("; cartpole: tanh reward output in every phase and both arms (paper: leaky "
                 "ReLU after pre-training) and no unsupervised exploration (paper 9000 steps), "
                 "as the loop that showed SDP's effect at this scale "
                 "(results/effect_bisection.md); the 48 labels are spent by 30k of the 100k "
                 "learning steps")
    notes.append(text)
    return cfg.override(note="; ".join(notes), **changes)


def _metaworld_preset(
    env_id: str, feedback: Feedback, *, sdp: bool, scale: str, human: bool, transfer: bool
) -> FeedbackConfig:
    """The Meta-World half of :func:`feedback_preset` (same arguments)."""
    name = get_task(env_id).short_name
    if human:
        raise ValueError("The human study ran on DMControl only (cartpole and pendulum).")
    if feedback != "preference":
        raise ValueError(f"The paper ran Meta-World with preference feedback only, not "
                         f"{feedback!r}; pass the values explicitly with FeedbackConfig(...).")
    if transfer and name != "door-open":
        raise ValueError(f"The Meta-World transfer target is door-open, not {name}.")
    row = _METAWORLD[name]
    notes = []
    if name in _MW_CHOSEN:
        notes.append(_MW_CHOSEN[name])
    if transfer:
        notes.append("door-open's budget 2000 is the paper's ablation budget; its use in the "
                     "transfer experiment is chosen (sec:Transfer_exp gives none)")
    cfg = FeedbackConfig(
        feedback="preference", sdp=sdp, budget=row.budget,
        feedback_frequency=row.feedback_frequency, queries_per_session=row.queries_per_session,
        segment_length=50, sampling="disagreement", unsup_as_suboptimal=True,
        reward_epochs=row.reward_epochs,
        feedback_activation="tanh" if sdp and name in _SDP_TANH_FEEDBACK else "leaky_relu",
        note="; ".join(notes))
    if scale == "paper":
        return cfg
    if scale != "cpu":
        raise ValueError(f"Unknown scale {scale!r}; choose 'paper' or 'cpu'.")
    frequency = row.feedback_frequency // _MW_CPU_FREQUENCY_DIVISOR
    notes.append(
        f"cpu scale: feedback every {frequency} env steps (paper {row.feedback_frequency}), so "
        "the paper's budget is (nearly) spent within the cpu SAC preset's 200k steps; 2000 "
        "unsupervised exploration steps (paper 9000); budget, queries per session, epochs, "
        "sampling, reward model and the 50000 random steps as the paper")
    return cfg.override(feedback_frequency=frequency, unsup_steps=2_000, scale="cpu",
                        note="; ".join(notes))
