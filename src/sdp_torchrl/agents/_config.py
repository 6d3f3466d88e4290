"""Typed SAC configuration."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

from sdp_torchrl.utils import override_fields

ActorScale = Literal["bounded_tanh", "biased_softplus"]
ACTOR_SCALES: tuple[str, ...] = ("bounded_tanh", "biased_softplus")
CriticLoss = Literal["l2", "smooth_l1"]
CRITIC_LOSSES: tuple[str, ...] = ("l2", "smooth_l1")
Activation = Literal["relu", "tanh"]
ACTIVATIONS: tuple[str, ...] = ("relu", "tanh")


@dataclass(frozen=True)
class SACConfig:
    """Every SAC hyperparameter the paper's tables list, plus the run length.

    Defaults are the paper's shared values (``tab:SAC_hyperparams_same``); the task- and
    experiment-specific ones come from :func:`sdp_torchrl.agents.sac_preset`.

    Attributes:
        hidden_sizes: width of each hidden layer of the actor and of each critic.
        batch_size: transitions per gradient step.
        actor_lr: actor learning rate.
        critic_lr: critic learning rate.
        alpha_lr: temperature learning rate.
        actor_betas: Adam betas of the actor.
        critic_betas: Adam betas of the critics.
        alpha_betas: Adam betas of the temperature.
        init_temperature: initial entropy temperature alpha.
        gamma: discount.
        tau: target smoothing coefficient (Polyak weight of the online critic).
        actor_update_freq: actor and temperature step every this many critic steps.
        target_update_freq: the target critics move every this many critic steps.
        updates_per_step: gradient steps per env step.
        log_std_bounds: bounds of the actor's log standard deviation (BPref's [-5, 2]),
            read with ``actor_scale="bounded_tanh"``.
        actor_scale: how the actor's second output head becomes a standard deviation:
            ``"bounded_tanh"`` (BPref/PEBBLE: log-std squashed into ``log_std_bounds``,
            initial std about 0.22) or ``"biased_softplus"`` (TorchRL's
            ``biased_softplus_1.0``: softplus shifted so the initial std is about 1,
            no upper bound).
        activation: the hidden activation of the actor and the critics: ``"relu"`` (the
            paper's, ``tab:SAC_hyperparams_same``) or ``"tanh"`` (TorchRL ``MLP``'s default).
        critic_loss: the critics' TD loss: ``"l2"`` (the paper's and BPref's MSE) or
            ``"smooth_l1"`` (Huber, TorchRL ``SACLoss``'s default).
        frames_per_batch: env steps collected with the current policy before the
            ``frames_per_batch * updates_per_step`` gradient steps that follow them
            (1: an update after every env step, as the paper's SAC; 1000: collect one
            cartpole episode, then update, the block schedule of the cpu preset).
        total_steps: env steps of the run.
        scale: ``"paper"`` or ``"cpu"``.
        note: how this preset departs from the paper (empty for ``paper`` presets).
    """

    hidden_sizes: tuple[int, ...] = (1024, 1024)
    batch_size: int = 1024
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    alpha_lr: float = 1e-4
    actor_betas: tuple[float, float] = (0.9, 0.999)
    critic_betas: tuple[float, float] = (0.9, 0.999)
    alpha_betas: tuple[float, float] = (0.9, 0.999)
    init_temperature: float = 0.1
    gamma: float = 0.99
    tau: float = 0.005
    actor_update_freq: int = 1
    target_update_freq: int = 2
    updates_per_step: int = 1
    log_std_bounds: tuple[float, float] = (-5.0, 2.0)
    actor_scale: ActorScale = "bounded_tanh"
    critic_loss: CriticLoss = "l2"
    activation: Activation = "relu"
    frames_per_batch: int = 1
    total_steps: int = 1_000_000
    scale: str = "paper"
    note: str = ""

    def __post_init__(self) -> None:
        if self.actor_scale not in ACTOR_SCALES:
            raise ValueError(f"actor_scale must be one of {ACTOR_SCALES}, not "
                             f"{self.actor_scale!r}.")
        if self.critic_loss not in CRITIC_LOSSES:
            raise ValueError(f"critic_loss must be one of {CRITIC_LOSSES}, not "
                             f"{self.critic_loss!r}.")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, not "
                             f"{self.activation!r}.")
        if int(self.frames_per_batch) < 1:
            raise ValueError(f"frames_per_batch must be a positive number of env steps, not "
                             f"{self.frames_per_batch!r}.")

    def note_values(self) -> dict[str, Any]:
        """What a preset's note may state (:func:`~sdp_torchrl.utils.with_note`): the fields
        by name, the networks' ``depth`` and ``width`` (of the first layer) and the gradient
        steps after each collected block (``batch_updates``)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(depth=len(self.hidden_sizes), width=self.hidden_sizes[0],
                      batch_updates=self.frames_per_batch * self.updates_per_step)
        return values

    def override(self, **changes: Any) -> SACConfig:
        """Returns a copy with some fields changed; unknown names raise a clear error.

        Lists (from YAML) are turned into tuples for the tuple-typed fields.
        """
        return override_fields(self, "SAC config", changes)
