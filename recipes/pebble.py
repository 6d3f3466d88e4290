"""PEBBLE and R-PEBBLE, with or without SDP (the paper's Algorithm 1, then PEBBLE).

Run::

    python recipes/pebble.py env_id=dmc:cartpole-swingup sdp=true scale=cpu
    python recipes/pebble.py env_id=dmc:walker-walk feedback=scalar sdp=false scale=paper
    python recipes/pebble.py method=rune sdp=true     # or recipes/rune.py sdp=true
    python recipes/pebble.py scale=paper device=cuda  # the paper's sizes, on a GPU

``method=`` swaps in RUNE, SURF, MRN or Deep TAMER (``sdp_torchrl.methods``): the loop and
every phase stay the same; each method overrides only what it adds.

Reads like the algorithm: random steps (the sub-optimal data), unsupervised exploration,
SDP's reward pre-training and agent update phase, then feedback sessions (select queries,
ask the teacher, persist, train the reward model, relabel the buffer) between SAC updates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from sdp_torchrl.agents import SACConfig, sac_preset
from sdp_torchrl.analysis import plot_curve
from sdp_torchrl.data import SuboptimalDataset, collect_suboptimal
from sdp_torchrl.human import HumanTeacher, HumanTeacherConfig
from sdp_torchrl.loop import FeedbackConfig, feedback_preset
from sdp_torchrl.methods import make_trainer, method_config, method_feedback_config, method_title
from sdp_torchrl.recipes import print_config_notes, register_resolvers, set_fields
from sdp_torchrl.training import (
    RunLogger,
    code_version,
    config_key,
    copy_finished_run,
    find_finished_run,
)
from sdp_torchrl.utils import resolve_device, write_text_atomic

register_resolvers()


def make_human_teacher(cfg: DictConfig, run_dir: Path) -> HumanTeacher:
    """A person labels in a browser (``fb.teacher=human``); the page opens before training."""
    teacher = HumanTeacher(run_dir / "human", cfg.env_id, HumanTeacherConfig(
        participant=cfg.human.participant, host=cfg.human.host, port=cfg.human.port,
        clip_size=cfg.human.clip_size, speed=cfg.human.speed, layout=cfg.human.layout,
        practice_pairs=cfg.human.practice_pairs, instructions_file=cfg.human.instructions_file,
        advice_file=cfg.human.advice_file, open_browser=cfg.human.open_browser,
        token=cfg.human.token, timeout_s=cfg.human.timeout_s))
    try:
        teacher.start()  # the participant reads the instructions and practises meanwhile
    except BaseException:
        teacher.close()  # e.g. the port is taken: free the folder lock
        raise
    return teacher


def make_prior_data(cfg: DictConfig, num: int, run_dir: Path) -> SuboptimalDataset | None:
    """``prior_policy``'s transitions in place of the random steps, collected once into the
    run folder (the transition-quality study, ``sec:transition_quality``)."""
    if cfg.prior_policy is None:
        return None
    path = run_dir / "prior_data"
    if path.exists():
        return SuboptimalDataset.load(path)
    return collect_suboptimal(cfg.env_id, num, policy=str(cfg.prior_policy), seed=cfg.seed,
                              path=path, source="high-quality", progress=cfg.progress,
                              device=cfg.device)


def resolve(
    cfg: DictConfig, device: torch.device
) -> tuple[SACConfig, FeedbackConfig, Any, dict[str, Any]]:
    """The run's SAC, feedback and method configs (presets, then the overrides), and the
    resolved mapping that ``config.yaml`` stores: ``cfg`` plus what was used. The method's
    config is ``None`` for PEBBLE."""
    sac_cfg = sac_preset(cfg.env_id, cfg.experiment, cfg.scale).override(**set_fields(cfg.sac))
    fb_cfg = feedback_preset(cfg.env_id, cfg.feedback, sdp=cfg.sdp, scale=cfg.scale,
                             human=cfg.experiment == "human")
    method_cfg = method_config(cfg.method, cfg.env_id, cfg.scale, set_fields(cfg.method_args))
    fb_cfg = method_feedback_config(cfg.method, fb_cfg, method_cfg).override(**set_fields(cfg.fb))
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["resolved_sac"] = {k: getattr(sac_cfg, k) for k in sac_cfg.__dataclass_fields__}
    resolved["resolved_feedback"] = {k: getattr(fb_cfg, k) for k in fb_cfg.__dataclass_fields__}
    resolved["resolved_device"] = str(device)
    resolved["code_version"] = code_version()  # a finished run is reused only by the same code
    if method_cfg is not None:
        resolved["resolved_method"] = {k: getattr(method_cfg, k)
                                       for k in method_cfg.__dataclass_fields__}
    return sac_cfg, fb_cfg, method_cfg, resolved


def run(cfg: DictConfig) -> dict[str, Any]:
    """Trains SAC from a scripted teacher's feedback; returns the run's summary."""
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    device = resolve_device(cfg.device)  # device=cuda without a GPU fails here, first
    run_dir = Path(cfg.run_dir)
    summary_path = run_dir / "summary.json"
    if summary_path.exists():
        print(f"Run in {run_dir} already finished; nothing to do.")
        return json.loads(summary_path.read_text())
    sac_cfg, fb_cfg, method_cfg, resolved = resolve(cfg, device)
    run_dir.mkdir(parents=True, exist_ok=True)
    # Re-running the same command resumes from run_dir/checkpoint (trainer.train).
    config_text = OmegaConf.to_yaml(resolved)
    (run_dir / "config.yaml").write_text(config_text)
    if cfg.reuse is not None:
        if not isinstance(cfg.reuse, str):
            raise ValueError(f"reuse must be a folder to search for finished runs (e.g. "
                             f"reuse=runs/experiments) or null, not {cfg.reuse!r}.")
        source = find_finished_run(cfg.reuse, config_key(config_text), exclude=run_dir)
        if source is not None:
            print(f"[pebble] {source} finished with the same settings; copying its results")
            summary = copy_finished_run(source, run_dir)
            if cfg.plot and not (run_dir / "curve.png").exists():
                title = f"{method_title(cfg.method, cfg.feedback, cfg.sdp)}, {cfg.env_id}"
                summary["plot"] = str(plot_curve(run_dir, title))
                write_text_atomic(summary_path, json.dumps(summary, indent=2))
            return summary
    print_config_notes("pebble", (sac_cfg.note, fb_cfg.note),
                       {**set_fields(cfg.sac), **set_fields(cfg.fb)})
    print(f"[pebble] training on {device}")
    logger = RunLogger(run_dir, resolved, wandb_mode=cfg.wandb.mode, project=cfg.wandb.project)
    teacher = make_human_teacher(cfg, run_dir) if fb_cfg.teacher == "human" else None
    try:
        prior_data = make_prior_data(cfg, fb_cfg.random_steps, run_dir)
        trainer = make_trainer(
            cfg.method, cfg.env_id, sac_cfg, fb_cfg, run_dir, logger, method_cfg=method_cfg,
            teacher=teacher, seed=cfg.seed, total_steps=cfg.total_steps,
            eval_every=cfg.eval_every, eval_episodes=cfg.eval_episodes, progress=cfg.progress,
            prior_data=prior_data, device=device)
        summary = trainer.train()
    finally:
        if teacher is not None:  # frees its port and folder, also when training fails
            teacher.close()
    summary.update({"env_id": cfg.env_id, "seed": cfg.seed, "method": cfg.method,
                    "feedback": cfg.feedback, "sdp": cfg.sdp, "run_dir": str(run_dir)})
    logger.close()
    if cfg.plot:
        title = f"{method_title(cfg.method, cfg.feedback, cfg.sdp)}, {cfg.env_id}"
        summary["plot"] = str(plot_curve(run_dir, title))
    write_text_atomic(summary_path, json.dumps(summary, indent=2))  # marks the run finished
    print(f"[pebble] final eval score {summary['final_score']:.1f} after {summary['steps']} "
          f"steps with {summary['labels']} labels; curve: {summary.get('plot')}")
    return summary


@hydra.main(config_path="configs", config_name="pebble", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
