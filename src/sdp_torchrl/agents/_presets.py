"""SAC presets keyed by task and experiment: the paper's tables, and CPU-sized versions.

The ``paper`` values come verbatim from the LaTeX source:

* ``tab:SAC_hyperparams_same`` (shared by all algorithms): Adam, discount 0.99, alpha lr
  1e-4, betas (0.9, 0.999) everywhere, tau 0.005, actor update frequency 1, critic target
  update frequency 2, init temperature 0.1, ReLU MLPs, one gradient update per env step.
* ``tab:SAC_env_specific_hyperparams`` (simulated teachers).
* ``tab:SAC_hyperparams_human`` (the human study on cartpole and pendulum).
"""

from __future__ import annotations

from typing import Literal

from sdp_torchrl.agents._config import SACConfig
from sdp_torchrl.envs import get_task
from sdp_torchrl.utils import with_note

Experiment = Literal["preference", "scalar", "human"]
Scale = Literal["paper", "cpu"]

EXPERIMENTS: tuple[str, ...] = ("preference", "scalar", "human")
SCALES: tuple[str, ...] = ("paper", "cpu")

# Tasks the env-specific table does not name take its "others" row; these are the ones
# that only appear in the transfer experiment (walker-stand prior, quadruped-run target).
_DMC_LR = {"walker-walk": 5e-4}
_DMC_STEPS_HALF = {"walker-walk", "cartpole-swingup"}
_MW_STEPS_HALF = {"door-lock", "window-open"}


def _paper(env_id: str, experiment: Experiment) -> SACConfig:
    task = get_task(env_id)
    name = task.short_name
    if experiment == "human":
        if name not in ("cartpole-swingup", "pendulum-swingup"):
            raise ValueError(
                f"The paper's human study ran only on dmc:cartpole-swingup and "
                f"dmc:pendulum-swingup, not {env_id!r}; use experiment='preference'."
            )
        # tab:SAC_hyperparams_human
        return SACConfig(hidden_sizes=(1024, 1024), batch_size=1024, actor_lr=1e-4,
                         critic_lr=1e-4, total_steps=300_000)
    if task.suite.name == "metaworld":
        steps = 500_000 if name in _MW_STEPS_HALF else 1_000_000
        return SACConfig(hidden_sizes=(256, 256, 256), batch_size=512, actor_lr=3e-4,
                         critic_lr=3e-4, total_steps=steps)
    if name == "cheetah-run":
        lr = 5e-5 if experiment == "preference" else 1e-4
    else:
        lr = _DMC_LR.get(name, 1e-4)
    small = name == "cartpole-swingup"
    return SACConfig(
        hidden_sizes=(256, 256) if small else (1024, 1024),
        batch_size=512 if small else 1024,
        actor_lr=lr,
        critic_lr=lr,
        total_steps=500_000 if name in _DMC_STEPS_HALF else 1_000_000,
    )


def _cpu(env_id: str, experiment: Experiment) -> SACConfig:
    paper = _paper(env_id, experiment)
    task = get_task(env_id)
    depth = len(paper.hidden_sizes)
    steps = 100_000 if task.suite.name == "dmc" else 200_000
    # The numbers of this config's fields come from the fields ({name}: utils.with_note), so
    # an override (sac.batch_size=...) rewrites them; the paper's are fixed here.
    note = (
        "cpu scale for 2 CPU cores: {depth}x{width} networks (paper "
        f"{depth}x{paper.hidden_sizes[0]}), batch {{batch_size}} (paper {paper.batch_size}), "
        "actor/critic/alpha lr {actor_lr:g}/{critic_lr:g}/{alpha_lr:g} (paper "
        f"{paper.actor_lr:g}/{paper.critic_lr:g}/{paper.alpha_lr:g}; raised because the run is "
        "shorter), {total_steps} env steps for SAC alone (paper "
        f"{paper.total_steps}; a feedback run's learning window is fb.schedule.learning_steps); "
        "and, as the loop that showed SDP's effect at this scale "
        "(results/archive/effect_bisection.md): block collection ({frames_per_batch} env steps "
        "with the current policy, then {batch_updates} updates; paper: an update after every "
        "step), the target critics moved every {target_update_freq} update(s) (paper: every "
        "2nd), and TorchRL's biased-softplus std (actor_scale={actor_scale}, initial std 1; "
        "paper: log-std tanh-bounded to [-5, 2]). Everything else as the paper."
    )
    return with_note(paper.override(
        hidden_sizes=(256,) * depth,
        batch_size=256,
        actor_lr=3e-4,
        critic_lr=3e-4,
        alpha_lr=3e-4,
        target_update_freq=1,
        actor_scale="biased_softplus",
        frames_per_batch=1000,
        total_steps=steps,
        scale="cpu",
    ), note)


def sac_preset(env_id: str, experiment: Experiment = "preference", scale: Scale = "paper") -> SACConfig:
    """The SAC hyperparameters for one task in one of the paper's experiments.

    A preset is keyed by task *and* experiment because the task alone does not decide the
    values: cheetah-run's learning rate differs between preference (5e-5) and scalar (1e-4)
    feedback, and cartpole-swingup's human-study SAC (2x1024, batch 1024, 0.3M steps) differs
    from its simulated-teacher SAC (2x256, batch 512, 0.5M steps).

    Args:
        env_id: a task id, e.g. ``"dmc:cheetah-run"``.
        experiment: ``"preference"`` or ``"scalar"`` (simulated teachers), or ``"human"``
            (the human study). The SAC oracle is compared against one of these.
        scale: ``"paper"`` (the tables exactly; needs a GPU) or ``"cpu"`` (scaled down for
            2 CPU cores; its ``note`` says how).

    Returns:
        A :class:`SACConfig`.

    Examples:
        >>> sac_preset("dmc:cheetah-run", "preference").actor_lr
        5e-05
        >>> sac_preset("dmc:cartpole-swingup", "human").hidden_sizes
        (1024, 1024)
    """
    if experiment not in EXPERIMENTS:
        raise ValueError(f"Unknown experiment {experiment!r}; choose one of {EXPERIMENTS}.")
    if scale not in SCALES:
        raise ValueError(f"Unknown scale {scale!r}; choose one of {SCALES}.")
    return _paper(env_id, experiment) if scale == "paper" else _cpu(env_id, experiment)
