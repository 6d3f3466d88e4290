"""Typed configuration of a human-in-the-loop run, with the paper's presets.

:class:`FeedbackConfig` groups the reward-model side of a run by meaning: SDP's phases
(:class:`SDPConfig`), the reward model (:class:`RewardModelConfig`), the queries and their
teacher (:class:`QueryConfig`) and the env-step schedule (:class:`ScheduleConfig`). Every
group is a frozen dataclass; string choices are ``Literal`` types, checked when a config is
built. ``override`` changes fields group by group, ``cfg.override(schedule={"random_steps":
5})``, the shape of the recipes' Hydra overrides (``fb.schedule.random_steps=5``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar, Literal, get_args, get_origin, get_type_hints

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.envs import get_task
from sdp_torchrl.utils import override_fields, with_note

Feedback = Literal["preference", "scalar"]
Scale = Literal["paper", "cpu"]
PretrainInit = Literal["pretrain", "zero"]
SuboptimalSource = Literal["random", "fake"]
PretrainForm = Literal["per_transition", "segment_sum"]
#: The reward model's output activations (``RewardEnsemble``'s).
OutputActivation = Literal["tanh", "leaky_relu", "sigmoid", "identity"]
Sampling = Literal["uniform", "disagreement", "entropy"]
InputStandardization = Literal["none", "random_steps"]
#: Which of a baseline's transitions its teacher may be asked about (``loop/_fairness.py``).
BaselinePool = Literal["paper", "online"]
#: B-Pref's scripted teachers (``sdp_torchrl.feedback.TEACHER_PRESETS``), or a person in a
#: browser (the recipes' ``human``).
TeacherPreset = Literal["oracle", "mistake", "noisy", "skip", "myopic", "equal", "human"]


def _check_choices(config: Any) -> None:
    """Raises a ValueError for a ``Literal``-typed field of ``config`` holding another value,
    naming the field (as ``<group>.<field>``), the value and the allowed ones."""
    hints = get_type_hints(type(config))
    for f in fields(config):
        hint = hints[f.name]
        if get_origin(hint) is not Literal:
            continue
        allowed = get_args(hint)
        value = getattr(config, f.name)
        if value not in allowed:
            name = f"{config.group}.{f.name}" if config.group else f.name
            raise ValueError(f"{name} must be one of {list(allowed)}, not {value!r}.")


@dataclass(frozen=True)
class SDPConfig:
    """SDP's two phases before the first feedback session, and their ablations.

    Every switch but ``enabled`` and ``unsup_as_suboptimal`` ablates a part of SDP
    (``fig:sensitivity_ablation_plots``, ``sec:sdp_component_studies``) and needs
    ``enabled``; a baseline has no prior data to ablate.

    Attributes:
        enabled: run SDP's two phases before the first feedback session (False: the
            baseline method alone).
        pretrain: phase 1, reward pre-training (False: the "agent update only" ablation;
            the model keeps its random initialisation and the prior rows keep their
            ``r_min`` pseudo-label until the first feedback session relabels them).
        agent_update: phase 2, the agent update phase (False: the "pre-training only"
            ablation). Without it nothing would fill the query pool before the first
            session, so the sub-optimal data enter the pool as in the baselines, and the
            first session is followed by PEBBLE's critic reset.
        pretrain_init: how phase 1 initialises the reward model: ``"pretrain"``
            (regression on the pseudo-labelled data) or ``"zero"`` (every weight and bias
            set to 0 in its place, ``sec:zero_weight_study``; outputs are then 0 =
            ``r_min``).
        suboptimal_source: the inputs of phase 1: ``"random"`` (the sub-optimal
            transitions) or ``"fake"`` (as many N(0, 1) observations and actions,
            ``sec:fake_input_study``). The agent buffer always gets the true sub-optimal
            transitions: the paper kept the agent update phase as is.
        relabel_prior: relabel the prior rows of the agent buffer with each new reward
            model (False: they stay at ``r_min`` in every relabel, the no-relabel ablation
            of ``sec:effect_relabel_replay_buffer``). With both phases off this is the
            Yu et al. (2022) baseline of ``sec:sdp_component_studies``: the prior data sit
            in the agent buffer at ``r_min``, then PEBBLE runs unchanged.
        unsup_as_suboptimal: in SDP runs, the exploration transitions
            (``schedule.unsup_steps``) join the sub-optimal data and stay out of the query
            pool; baselines ignore it.
        pretrain_form: ``"per_transition"`` or ``"segment_sum"`` (see PretrainMSELoss;
            segments of ``queries.segment_length`` steps).
        pretrain_activation: the reward model's output activation in phase 1 (tanh).
        pretrain_max_epochs: upper bound of phase 1's epochs.
        pretrain_target_mse: phase 1 stops at the first epoch whose full-data MSE to
            ``r_min`` is below this (see :func:`~sdp_torchrl.sdp.pretrain_reward_model`).
    """

    group: ClassVar[str] = "sdp"

    enabled: bool = False
    pretrain: bool = True
    agent_update: bool = True
    pretrain_init: PretrainInit = "pretrain"
    suboptimal_source: SuboptimalSource = "random"
    relabel_prior: bool = True
    unsup_as_suboptimal: bool = True
    pretrain_form: PretrainForm = "per_transition"
    pretrain_activation: OutputActivation = "tanh"
    pretrain_max_epochs: int = 50
    pretrain_target_mse: float = 1e-3

    def __post_init__(self) -> None:
        _check_choices(self)
        if not float(self.pretrain_target_mse) > 0:
            raise ValueError(f"sdp.pretrain_target_mse must be a positive MSE, not "
                             f"{self.pretrain_target_mse!r}.")
        ablated = [f"sdp.{name}" for name, full in (
            ("pretrain", self.pretrain), ("agent_update", self.agent_update),
            ("pretrain_init", self.pretrain_init == "pretrain"),
            ("suboptimal_source", self.suboptimal_source == "random"),
            ("relabel_prior", self.relabel_prior)) if not full]
        if ablated and not self.enabled:
            raise ValueError(f"{ablated} ablate SDP's phases and act only with sdp.enabled="
                             "true (the recipes' sdp=true); a baseline has no prior data to "
                             "ablate.")
        if not self.pretrain and (self.pretrain_init != "pretrain"
                                  or self.suboptimal_source != "random"):
            raise ValueError("sdp.pretrain_init and sdp.suboptimal_source change the "
                             "pre-training phase; they need sdp.pretrain=true.")
        if self.pretrain_init == "zero" and self.suboptimal_source != "random":
            raise ValueError("sdp.pretrain_init='zero' reads no data, so sdp.suboptimal_source="
                             f"{self.suboptimal_source!r} would change nothing.")
        if self.enabled and not self.pretrain and not self.agent_update and self.relabel_prior:
            raise ValueError("Neither SDP phase with the prior data relabelled is the baseline: "
                             "use sdp.enabled=false (sdp=false); with sdp.relabel_prior=false "
                             "it is the Yu et al. (2022) baseline.")

    def override(self, **changes: Any) -> SDPConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "SDP config", changes)


@dataclass(frozen=True)
class RewardModelConfig:
    """The reward model and how each feedback session trains it
    (``tab:reward_model_hyperparameters``).

    Attributes:
        num_members: ensemble size (PEBBLE: 3).
        hidden_sizes: hidden layers of each member (4x128).
        feedback_activation: the output activation in the feedback phase (and from the
            start in a baseline; SDP's phase 1 uses ``sdp.pretrain_activation``).
        lr: Adam learning rate.
        batch_size: labelled queries per step (per member: each member draws its own
            batch).
        max_epochs: maximum passes over the labels per session.
        stop_accuracy: stop a session's training early above this accuracy (BPref: 0.97;
            preferences only, a rating loss has no accuracy).
        input_standardization: ``"none"`` (the paper and PEBBLE: raw observations) or
            ``"random_steps"``: the reward reads its inputs standardised by the mean and std
            of the run's random steps (the sub-optimal data; a baseline's seed steps, the
            same transitions), fixed from then on (not a paper setting).
        one_optimizer: one Adam from SDP's pre-training through every feedback session,
            its moments carried over (False: pre-training has an Adam of its own, then the
            sessions share one).
    """

    group: ClassVar[str] = "reward_model"

    num_members: int = 3
    hidden_sizes: tuple[int, ...] = (128, 128, 128, 128)
    feedback_activation: OutputActivation = "leaky_relu"
    lr: float = 3e-4
    batch_size: int = 128
    max_epochs: int = 50
    stop_accuracy: float = 0.97
    input_standardization: InputStandardization = "none"
    one_optimizer: bool = False

    def __post_init__(self) -> None:
        _check_choices(self)

    def override(self, **changes: Any) -> RewardModelConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "reward model config", changes)


@dataclass(frozen=True)
class QueryConfig:
    """What the teacher is asked, how much, and who answers.

    Attributes:
        kind: ``"preference"`` (PEBBLE family, Bradley-Terry on segment pairs) or
            ``"scalar"`` (R-PEBBLE, MSE on ratings of single segments).
        budget: total labels (skipped queries do not count).
        per_session: labels asked for per session.
        sampling: ``"uniform"``, ``"disagreement"`` or ``"entropy"`` (preferences only:
            a single segment has no preference entropy).
        candidate_multiplier: candidates drawn per query for the selector (BPref: 10).
        segment_length: steps per segment (the paper: 50).
        pool_episodes: episodes kept in the query pool (PEBBLE: 100).
        teacher: the scripted teacher preset (``oracle``, ``mistake``, ``noisy``,
            ``skip``, ``myopic``, ``equal``; preferences) or ``human`` (the recipes open
            a browser page); ignored when a teacher object is given.
        baseline_pool: what a baseline's teacher may be asked about: ``"paper"`` (the
            paper's fairness rule: its random steps and exploration enter the query pool)
            or ``"online"`` (only its learning-phase transitions, as in SDP's pool; the
            random steps stay in its agent buffer, and its first session waits for one
            episode of the learning phase). SDP runs ignore it.
    """

    group: ClassVar[str] = "queries"

    kind: Feedback = "preference"
    budget: int = 100
    per_session: int = 20
    sampling: Sampling = "uniform"
    candidate_multiplier: int = 10
    segment_length: int = 50
    pool_episodes: int = 100
    teacher: TeacherPreset = "oracle"
    baseline_pool: BaselinePool = "paper"

    def __post_init__(self) -> None:
        _check_choices(self)
        if self.kind == "scalar" and self.sampling == "entropy":
            raise ValueError("queries.sampling='entropy' needs preference pairs; scalar "
                             "queries take 'uniform' or 'disagreement'.")

    def override(self, **changes: Any) -> QueryConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "query config", changes)


@dataclass(frozen=True)
class ScheduleConfig:
    """How many env steps each phase of the run takes (the trainer's module docstring
    lists the phases).

    Attributes:
        random_steps: uniform random actions at the start: SDP's sub-optimal data, and
            every baseline's seed steps (the paper's fairness rule).
        unsup_steps: PEBBLE's unsupervised state-entropy exploration steps.
        learning_steps: env steps after the random steps and the exploration phase (SDP's
            agent update phase and the feedback phase, or the baseline's warm-up and
            feedback phase):
            the one setting of a feedback run's length, which is
            ``random_steps + unsup_steps + learning_steps`` (:meth:`run_length`), so a
            change of the data amount or of the exploration length leaves the learning
            window as it is. The default is the paper's 500k-step DMControl runs
            (500k - 50k random - 9k exploration); the presets set each task's.
        feedback_frequency: env steps between feedback sessions.
        agent_update_steps: length of SDP's agent update phase; None: the feedback
            frequency (the paper's choice).
        reset_updates: gradient steps after PEBBLE's critic reset.
        critic_reset: reset the critic after PEBBLE's first session (PEBBLE's rule); False
            keeps what it learned before, as a loop that never resets it does.
        warmup_steps: baselines only: SDP's agent update phase without SDP's pre-training
            and pseudo-labels. The critic is reset (with ``reset_updates`` steps), then SAC
            learns this many env steps on the still untrained reward model, their
            transitions in the query pool (with ``queries.baseline_pool="online"`` they
            are its first episodes), before the first session; ``critic_reset`` still
            says whether the critic is reset after that session (SDP's is not). 0 (the
            paper's baselines) holds the first session right after exploration. The
            steps count in ``learning_steps``.
    """

    group: ClassVar[str] = "schedule"

    random_steps: int = 50_000
    unsup_steps: int = 9_000
    learning_steps: int = 441_000
    feedback_frequency: int = 20_000
    agent_update_steps: int | None = None
    reset_updates: int = 100
    critic_reset: bool = True
    warmup_steps: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.warmup_steps, int) or self.warmup_steps < 0:
            raise ValueError(f"schedule.warmup_steps must be a number of env steps >= 0, not "
                             f"{self.warmup_steps!r}.")
        if not isinstance(self.learning_steps, int) or self.learning_steps <= 0:
            raise ValueError(f"schedule.learning_steps must be a positive number of env steps "
                             f"(the run is random + exploration + learning steps long), not "
                             f"{self.learning_steps!r}.")
        if self.warmup_steps >= self.learning_steps:
            raise ValueError(f"schedule.warmup_steps ({self.warmup_steps}) takes the whole "
                             f"learning window (learning_steps={self.learning_steps}): no "
                             "feedback would follow it; make it shorter.")

    def run_length(self) -> int:
        """Env steps of the whole run: random + exploration + ``learning_steps``."""
        return int(self.random_steps) + int(self.unsup_steps) + int(self.learning_steps)

    def override(self, **changes: Any) -> ScheduleConfig:
        """A copy with some fields changed; unknown names raise a clear error."""
        return override_fields(self, "schedule config", changes)


_GROUPS: dict[str, type] = {"sdp": SDPConfig, "reward_model": RewardModelConfig,
                            "queries": QueryConfig, "schedule": ScheduleConfig}


@dataclass(frozen=True)
class FeedbackConfig:
    """Everything the reward-model side of a run needs, in four groups
    (``tab:reward_model_hyperparameters``).

    Attributes:
        sdp: SDP's phases and their ablations (:class:`SDPConfig`).
        reward_model: the reward model and its training (:class:`RewardModelConfig`).
        queries: what is asked, how much, and the teacher (:class:`QueryConfig`).
        schedule: env steps of each phase (:class:`ScheduleConfig`).
        scale: ``"paper"`` or ``"cpu"``.
        note: what is chosen rather than taken from the paper, and how a cpu preset is
            scaled down.

    Examples:
        >>> cfg = FeedbackConfig(sdp=SDPConfig(enabled=True))
        >>> cfg = cfg.override(schedule={"random_steps": 5_000}, queries={"budget": 48})
        >>> cfg.schedule.random_steps, cfg.queries.budget, cfg.sdp.enabled
        (5000, 48, True)
    """

    group: ClassVar[str] = ""  # its fields' names stand alone in messages

    sdp: SDPConfig = field(default_factory=SDPConfig)
    reward_model: RewardModelConfig = field(default_factory=RewardModelConfig)
    queries: QueryConfig = field(default_factory=QueryConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    scale: Scale = "paper"
    note: str = ""

    def __post_init__(self) -> None:
        for name, cls in _GROUPS.items():
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"FeedbackConfig.{name} must be a {cls.__name__}, not "
                                f"{getattr(self, name)!r}; change single fields with "
                                f"override({name}={{...}}).")
        _check_choices(self)
        if self.sdp.enabled and self.schedule.warmup_steps:
            raise ValueError("schedule.warmup_steps is a baseline's stand-in for SDP's agent "
                             "update phase; an SDP run sets that phase's length with "
                             "schedule.agent_update_steps (set schedule.warmup_steps=0).")
        if (self.queries.baseline_pool == "online"
                and 0 < self.schedule.warmup_steps < self.queries.segment_length):
            raise ValueError(f"With queries.baseline_pool='online' the warm-up's steps are the "
                             f"first session's whole pool: schedule.warmup_steps "
                             f"({self.schedule.warmup_steps}) must be at least one segment "
                             f"(queries.segment_length={self.queries.segment_length}).")

    def run_length(self) -> int:
        """Env steps of the whole run (:meth:`ScheduleConfig.run_length`)."""
        return self.schedule.run_length()

    def override(self, **changes: Any) -> FeedbackConfig:
        """A copy with some fields changed, group by group.

        A group takes a mapping of its own fields (merged into the group: the others keep
        their values) or a whole group config; ``scale`` and ``note`` take values. This is
        the shape of the recipes' nested ``fb`` section, so
        ``cfg.override(**set_fields(hydra_cfg.fb))`` applies ``fb.schedule.random_steps=5``.

        Args:
            **changes: ``sdp``, ``reward_model``, ``queries``, ``schedule`` (mappings or
                group configs), ``scale``, ``note``.

        Raises:
            ValueError: for an unknown name (naming the group of a field given at the top
                level, e.g. ``budget`` -> ``queries``) or an unknown field of a group.

        Examples:
            >>> FeedbackConfig().override(schedule={"random_steps": 5}).schedule.random_steps
            5
        """
        misplaced = {k: g for k in changes for g, cls in _GROUPS.items()
                     if k not in _GROUPS and k in {f.name for f in fields(cls)}}
        if misplaced:
            hint = ", ".join(f"{k} -> {g}={{{k!r}: ...}}" for k, g in misplaced.items())
            raise ValueError(f"{sorted(misplaced)} are fields of a group; pass them in it: "
                             f"{hint}.")
        resolved = {k: getattr(self, k).override(**v) if k in _GROUPS and isinstance(v, Mapping)
                    else v for k, v in changes.items()}
        return override_fields(self, "feedback config", resolved)

    def note_values(self) -> dict[str, Any]:
        """What a preset's note may state (:func:`~sdp_torchrl.utils.with_note`): every
        group's fields by name, the feedback sessions' share of the learning window
        (``feedback_share``) and the learning step by which the budget is spent
        (``budget_spent_by``, when the window is set)."""
        values = {f.name: getattr(getattr(self, group), f.name)
                  for group, cls in _GROUPS.items() for f in fields(cls)}
        learning, frequency = values["learning_steps"], values["feedback_frequency"]
        sessions = -(-values["budget"] // values["per_session"])
        values["feedback_share"] = f"{frequency / learning:.0%}" if learning else "-"
        values["budget_spent_by"] = sessions * frequency if learning else "-"
        return values

    def to_dict(self) -> dict[str, Any]:
        """The config as nested plain values (what a run's ``config.yaml`` stores as
        ``resolved_feedback``)."""
        return asdict(self)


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
    "door-open": "door-open's paper-scale feedback frequency (5000 env steps) is chosen (the "
                 "paper gives none; at 10000, only ~94 of the 100 sessions that the paper's "
                 "2000 labels need would fit in the 1M-step run); its queries per session are "
                 "the table's 'others' row",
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
_CPU_SESSIONS_PER_WINDOW = 20  # feedback frequency = 5% of the learning window


def feedback_preset(
    env_id: str,
    feedback: Feedback = "preference",
    *,
    sdp: bool = False,
    scale: Scale = "paper",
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
        >>> feedback_preset("dmc:cartpole-swingup").queries.budget
        48
        >>> feedback_preset("metaworld:hammer", sdp=True).reward_model.feedback_activation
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
            notes.append("transfer budget {budget} is chosen (sec:Transfer_exp gives none)")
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
        notes.append("budget {budget} is chosen (the paper gives no scalar budgets)")
    activation = "tanh" if sdp and name in _SDP_TANH_FEEDBACK and not human else "leaky_relu"
    cfg = FeedbackConfig(
        sdp=SDPConfig(enabled=sdp, unsup_as_suboptimal=unsup_sub),
        reward_model=RewardModelConfig(feedback_activation=activation),
        queries=QueryConfig(kind=feedback, budget=budget, per_session=per_session),
        schedule=_paper_schedule(env_id, "human" if human else feedback))
    if scale == "paper":
        return with_note(cfg, "; ".join(notes))
    if scale != "cpu":
        raise ValueError(f"Unknown scale {scale!r}; choose 'paper' or 'cpu'.")
    cartpole = name == "cartpole-swingup"
    # The loop reported to show SDP's effect on cartpole at this scale used a tanh output in
    # every phase and no exploration phase (docs/results.md). Scripted preferences only:
    # scalar ratings (Deep TAMER's Q* ratings reach ~100) need an unbounded output.
    cartpole_preference = cartpole and not human and feedback == "preference"
    learning, unsup = _CPU_LEARNING_STEPS, 0 if cartpole_preference else 2_000
    # The paper's DMControl sessions come every 20000 of about 450k learning steps (4.4%);
    # the cpu window keeps that share (5%).
    frequency = learning // _CPU_SESSIONS_PER_WINDOW
    schedule: dict[str, Any] = {"feedback_frequency": frequency, "unsup_steps": unsup,
                                "learning_steps": learning}
    reward_model: dict[str, Any] = {}
    # Every number of a field's comes from the field ({name}: utils.with_note), so an
    # override (fb.schedule.learning_steps=...) rewrites it; the paper's numbers are fixed.
    text = ("cpu scale: {learning_steps} learning steps after the {random_steps} random steps "
            "(the sub-optimal data, as the paper) and the exploration (paper: 1M or 500k steps "
            "in all); feedback every {feedback_frequency} env steps, {feedback_share} of "
            "the learning window (paper 20000 of about 450k); the {budget} labels "
            "({per_session} a session) are spent by learning step {budget_spent_by} of "
            "{learning_steps}; {unsup_steps} unsupervised exploration steps (paper 9000); reward "
            "model {num_members}x{hidden_sizes} as the paper; the SAC side follows the cpu SAC "
            "preset")
    if cartpole:
        # From raw observations the reward learns the pole's angular speed (std 1.5 rad/s over
        # the random steps) rather than its angle (cos θ, std 0.13) and pays for spinning;
        # standardised inputs teach it the angle (docs/results.md). Every cartpole teacher:
        # the cause lies in the reward's inputs, not in who labels.
        reward_model.update(input_standardization="random_steps")
        text += ("; cartpole: reward inputs standardised by the random steps' mean and std in "
                 "both arms (input_standardization={input_standardization}; paper: raw "
                 "observations, from which the reward learns the pole's speed, not its angle; "
                 "docs/results.md)")
        if human:
            text += ", measured with scripted preferences and ratings, not yet with a human"
    if cartpole_preference:
        reward_model.update(feedback_activation="tanh")
        text += ("; {feedback_activation} reward output in every phase and both arms and no "
                 "exploration phase (paper: leaky ReLU after pre-training, and exploration), as "
                 "the loop that showed SDP's effect at this scale; docs/results.md")
    notes.append(text)
    return with_note(cfg.override(schedule=schedule, reward_model=reward_model, scale="cpu"),
                     "; ".join(notes))


def _metaworld_preset(
    env_id: str, feedback: Feedback, *, sdp: bool, scale: Scale, human: bool, transfer: bool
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
        sdp=SDPConfig(enabled=sdp, unsup_as_suboptimal=True),
        reward_model=RewardModelConfig(
            max_epochs=row.reward_epochs,
            feedback_activation="tanh" if sdp and name in _SDP_TANH_FEEDBACK else "leaky_relu"),
        queries=QueryConfig(kind="preference", budget=row.budget,
                            per_session=row.queries_per_session, segment_length=50,
                            sampling="disagreement"),
        schedule=_paper_schedule(env_id, "preference", feedback_frequency=row.feedback_frequency))
    if scale == "paper":
        return with_note(cfg, "; ".join(notes))
    if scale != "cpu":
        raise ValueError(f"Unknown scale {scale!r}; choose 'paper' or 'cpu'.")
    frequency = row.feedback_frequency // _MW_CPU_FREQUENCY_DIVISOR
    notes.append(
        "cpu scale: feedback every {feedback_frequency} env steps (paper "
        f"{row.feedback_frequency}), so the paper's budget is (nearly) spent within the cpu SAC "
        "preset's run ({learning_steps} learning steps after the random steps and the "
        "exploration); {unsup_steps} unsupervised exploration steps (paper 9000); budget "
        "{budget}, {per_session} queries per session, {max_epochs} epochs, {sampling} sampling, "
        "the reward model and the {random_steps} random steps as the paper")
    schedule = ScheduleConfig(feedback_frequency=frequency, unsup_steps=2_000)
    # The run as long as the cpu SAC preset's (200k env steps in all).
    learning = (sac_preset(env_id, "preference", "cpu").total_steps - schedule.random_steps
                - schedule.unsup_steps)
    return with_note(cfg.override(schedule=schedule.override(learning_steps=learning),
                                  scale="cpu"), "; ".join(notes))


def _paper_schedule(env_id: str, experiment: str, **fields: Any) -> ScheduleConfig:
    """The paper's schedule: its runs are the SAC table's ``total_steps`` long in all, so the
    learning window is what the random steps and the exploration leave of them."""
    schedule = ScheduleConfig(**fields)
    total = sac_preset(env_id, experiment, "paper").total_steps
    return schedule.override(
        learning_steps=total - schedule.random_steps - schedule.unsup_steps)
