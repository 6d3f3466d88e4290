"""PEBBLE and R-PEBBLE, with or without SDP, from a ``recipes/configs/pebble.yaml`` config:
what ``recipes/pebble.py`` and every method recipe run.

Reads like the algorithm: random steps (the sub-optimal data), unsupervised exploration,
SDP's reward pre-training and agent update phase, then feedback sessions (select queries,
ask the teacher, persist, train the reward model, relabel the buffer) between SAC updates.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig

from sdp_torchrl.agents import SACConfig, sac_preset
from sdp_torchrl.analysis import plot_curve
from sdp_torchrl.data import SuboptimalDataset, collect_suboptimal
from sdp_torchrl.human import HumanTeacher, HumanTeacherConfig, LabelServer
from sdp_torchrl.loop import FeedbackConfig, feedback_preset
from sdp_torchrl.methods import make_trainer, method_config, method_feedback_config, method_title
from sdp_torchrl.recipes._config import print_config_notes, resolved_config, set_fields
from sdp_torchrl.training import (
    RunFolder,
    RunLogger,
    machine_load,
    phase_steps,
    speed_record,
)
from sdp_torchrl.utils import resolve_device


def human_teacher_config(cfg: DictConfig) -> HumanTeacherConfig:
    """The :class:`HumanTeacherConfig` of a run's ``human`` section.

    Args:
        cfg: the run's config.
    """
    return HumanTeacherConfig(
        participant=cfg.human.participant, host=cfg.human.host, port=cfg.human.port,
        clip_size=cfg.human.clip_size, speed=cfg.human.speed, layout=cfg.human.layout,
        practice_pairs=cfg.human.practice_pairs, instructions_file=cfg.human.instructions_file,
        advice_file=cfg.human.advice_file, open_browser=cfg.human.open_browser,
        token=cfg.human.token, timeout_s=cfg.human.timeout_s)


def make_human_teacher(cfg: DictConfig, run_dir: Path, *, budget: int | None = None,
                       per_session: int | None = None,
                       page: LabelServer | None = None) -> HumanTeacher:
    """A person labels in a browser (``fb.queries.teacher=human``); the page opens before
    training.

    Args:
        cfg: the run's config; its ``human`` section configures the page.
        run_dir: the run's folder; the teacher writes under ``run_dir/human``.
        budget: the run's label budget, shown on the page as progress.
        per_session: queries per session, for the page's count of sessions.
        page: a study's running page to serve the run on (its socket outlives the run);
            None serves one of the run's own on ``human.host`` / ``human.port``.
    """
    teacher = HumanTeacher(run_dir / "human", cfg.env_id, human_teacher_config(cfg),
                           budget=budget, per_session=per_session, server=page)
    try:
        teacher.start()  # the participant reads the instructions and practises meanwhile
    except BaseException:
        teacher.close()  # e.g. the port is taken: free the folder lock
        raise
    return teacher


def make_prior_data(cfg: DictConfig, num: int, run_dir: Path) -> SuboptimalDataset | None:
    """``prior_policy``'s transitions in place of the random steps, collected once into the
    run folder (the transition-quality study, ``sec:transition_quality``).

    Args:
        cfg: the run's config (``prior_policy``, ``env_id``, ``seed``, ``device``).
        num: how many transitions (the run's random steps).
        run_dir: the run's folder; the data goes to ``run_dir/prior_data``.
    """
    if cfg.prior_policy is None:
        return None
    path = run_dir / "prior_data"
    if path.exists():
        return SuboptimalDataset.load(path)
    return collect_suboptimal(cfg.env_id, num, policy=str(cfg.prior_policy), seed=cfg.seed,
                              path=path, source="high-quality", progress=cfg.progress,
                              device=cfg.device)


def resolve_pebble_config(
    cfg: DictConfig, device: torch.device
) -> tuple[SACConfig, FeedbackConfig, Any, dict[str, Any]]:
    """The run's SAC, feedback and method configs (presets, then the overrides), and the
    resolved mapping that ``config.yaml`` stores: ``cfg`` plus what was used. The method's
    config is ``None`` for PEBBLE.

    Args:
        cfg: the run's config.
        device: the resolved device, recorded as ``resolved_device``.
    """
    sac_cfg = sac_preset(cfg.env_id, cfg.experiment, cfg.scale).override(**set_fields(cfg.sac))
    fb_cfg = feedback_preset(cfg.env_id, cfg.feedback, sdp=cfg.sdp, scale=cfg.scale,
                             human=cfg.experiment == "human")
    method_cfg = method_config(cfg.method, cfg.env_id, cfg.scale, set_fields(cfg.method_args))
    fb_cfg = method_feedback_config(cfg.method, fb_cfg, method_cfg).override(**set_fields(cfg.fb))
    return sac_cfg, fb_cfg, method_cfg, resolved_config(cfg, device, sac_cfg, fb_cfg, method_cfg)


#: What may differ when a run folder's run resumes, besides its length, threads and device
#: (RunFolder.ALWAYS_RESUMABLE): how the human teacher's page is served. Any other change
#: is refused (RunFolder.check_same_settings).
RESUMABLE_CHANGES = ("human.host", "human.port", "human.open_browser", "human.token",
                     "human.timeout_s")


def run_pebble(cfg: DictConfig, *, page: LabelServer | None = None) -> dict[str, Any]:
    """Trains SAC from a scripted (or human) teacher's feedback; returns the run's summary.

    Re-running the same config resumes from ``run_dir/checkpoint``, and skips a finished
    run; with ``reuse`` set, a finished run with the same settings is copied instead. A
    ``run_dir`` holding a run with other settings (but its length, threads, device and those
    of ``RESUMABLE_CHANGES``) is refused, naming them.

    Args:
        cfg: a ``recipes/configs/pebble.yaml`` config (or one of the method configs built
            on it), composed by Hydra.
        page: for a human teacher, a study's running labelling page to serve the run on
            (``recipes/human_study.py``: one socket for both runs); None serves the run's own.
    """
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    device = resolve_device(cfg.device)  # device=cuda without a GPU fails here, first
    folder = RunFolder(cfg.run_dir, "pebble")
    sac_cfg, fb_cfg, method_cfg, resolved = resolve_pebble_config(cfg, device)
    folder.check_same_settings(resolved, may_change=RESUMABLE_CHANGES)
    if (summary := folder.finished()) is not None:
        return summary
    # Re-running the same command resumes from run_dir/checkpoint (trainer.train).
    config_text = folder.write_config(resolved)
    title = f"{method_title(cfg.method, cfg.feedback, cfg.sdp)}, {cfg.env_id}"
    plot = (lambda run_dir: plot_curve(run_dir, title)) if cfg.plot else None
    if (summary := folder.reuse(cfg.reuse, config_text, plot=plot)) is not None:
        return summary
    print_config_notes("pebble", (sac_cfg.note, fb_cfg.note),
                       {"sac": set_fields(cfg.sac), "fb": set_fields(cfg.fb)})
    print(f"[pebble] training on {device}")
    run_dir = folder.path
    logger = RunLogger(run_dir, resolved, wandb_mode=cfg.wandb.mode, project=cfg.wandb.project)
    teacher = (make_human_teacher(cfg, run_dir, budget=fb_cfg.queries.budget,
                                  per_session=fb_cfg.queries.per_session, page=page)
               if fb_cfg.queries.teacher == "human" else None)
    load_start = machine_load()
    try:
        prior_data = make_prior_data(cfg, fb_cfg.schedule.random_steps, run_dir)
        trainer = make_trainer(
            cfg.method, cfg.env_id, sac_cfg, fb_cfg, run_dir, logger, method_cfg=method_cfg,
            teacher=teacher, seed=cfg.seed,
            eval_every=cfg.eval_every, eval_episodes=cfg.eval_episodes, progress=cfg.progress,
            prior_data=prior_data, device=device)
        summary = trainer.train()
        if teacher is not None:
            teacher.finish()  # the page: this run asks nothing more
    finally:
        if teacher is not None:  # frees its port and folder, also when training fails
            teacher.close()
    summary.update({"env_id": cfg.env_id, "seed": cfg.seed, "method": cfg.method,
                    "feedback": cfg.feedback, "sdp": cfg.sdp, "run_dir": str(run_dir),
                    "speed": speed_record(
                        trainer.timings,
                        phase_steps(fb_cfg.to_dict(), trainer.total_steps, trainer.task.episode_length),
                        load_start=load_start, load_end=machine_load())})
    # The figure goes to wandb too, so it is drawn before the wandb run closes.
    logged_plot = (lambda run_dir: logger.log_image("curve", plot(run_dir))) if plot else None
    folder.finish(summary, plot=logged_plot)  # marks the run finished
    logger.close()
    print(f"[pebble] final eval score {summary['final_score']:.1f} after {summary['steps']} "
          f"steps with {summary['labels']} labels; curve: {summary.get('plot')}")
    return summary
