"""SAC oracle: SAC on the true reward, the upper bound of every table in the paper, from a
``recipes/configs/sac.yaml`` config: what ``recipes/sac.py`` runs, and the transfer recipe's
prior-task policy."""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl._utils import timeit
from tqdm.auto import tqdm

from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.data import make_agent_buffer
from sdp_torchrl.envs import make_env
from sdp_torchrl.recipes._config import set_fields
from sdp_torchrl.training import (
    RunFolder,
    RunLogger,
    evaluate,
    load_checkpoint,
    machine_load,
    make_collector,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from sdp_torchrl.utils import resolve_device


def run_sac(cfg: DictConfig) -> dict[str, Any]:
    """Trains and evaluates SAC on the true reward; returns a summary of the run.

    Re-running the same config resumes from ``run_dir/checkpoint`` (the env restarts at an
    episode boundary; the replay buffer, networks, optimisers, RNG states and step count
    are restored) and skips a finished run; a larger ``total_steps`` trains it further.
    The env steps on the CPU; the networks, the replay buffer and the updates live on
    ``device`` (``auto``: a GPU where torch sees one). A checkpoint resumes on any device.

    Args:
        cfg: a ``recipes/configs/sac.yaml`` config, composed by Hydra.
    """
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    device = resolve_device(cfg.device)  # device=cuda without a GPU fails here, first
    sac_cfg = sac_preset(cfg.env_id, cfg.experiment, cfg.scale).override(**set_fields(cfg.sac))
    total_steps = int(cfg.total_steps or sac_cfg.total_steps)
    folder = RunFolder(cfg.run_dir, "sac")
    run_dir = folder.path
    ckpt_dir = run_dir / "checkpoint"
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["resolved_sac"] = {k: getattr(sac_cfg, k) for k in sac_cfg.__dataclass_fields__}
    resolved["resolved_device"] = str(device)
    # Besides its length, threads and device (RunFolder.ALWAYS_RESUMABLE), how a run is
    # logged and recorded may change; any other change needs its own run_dir.
    folder.check_same_settings(resolved, may_change=(
        "resume", "log_every", "checkpoint_every", "video", "video_size", "video_frames"))

    state = None
    if (ckpt_dir / "state.pt").exists():
        if not cfg.resume:
            raise FileExistsError(f"{run_dir} already holds a run; pass resume=true or a new run_dir.")
        state = load_checkpoint(ckpt_dir / "state.pt")
        if state["done_steps"] >= total_steps and (summary := folder.finished()) is not None:
            return summary
    torch.manual_seed(cfg.seed)
    folder.write_config(resolved)
    if sac_cfg.note:
        print(f"[sac] {sac_cfg.note}")
    print(f"[sac] training on {device}")

    env = make_env(cfg.env_id, seed=cfg.seed)
    eval_env = make_env(cfg.env_id, seed=cfg.seed + 10_000, render_size=cfg.video_size)
    obs_dim = env.observation_spec["observation"].shape[-1]
    agent = SACAgent(sac_cfg, obs_dim, env.action_spec, reward_key="reward", device=device)
    capacity = int(cfg.buffer_capacity or total_steps)
    if state is not None and state["buffer_capacity"] != capacity:
        # The stored buffer can only be loaded into storage of its own size.
        print(f"[sac] keeping the checkpoint's buffer capacity {state['buffer_capacity']}")
        capacity = state["buffer_capacity"]
    # Scratch files of a crashed process; a resumed buffer is reloaded from the checkpoint.
    shutil.rmtree(run_dir / "buffer_storage", ignore_errors=True)
    buffer = make_agent_buffer(capacity, sac_cfg.batch_size,
                               scratch_dir=run_dir / "buffer_storage", device=device)
    logger = RunLogger(run_dir, resolved, wandb_mode=cfg.wandb.mode, project=cfg.wandb.project,
                       resume_id=state["wandb_id"] if state else None)

    done_steps = 0
    if state is not None:
        agent.load_state_dict(state["agent"])
        buffer.loads(str(ckpt_dir / "buffer"))
        set_rng_state(state["rng"])
        done_steps = state["done_steps"]
        print(f"[sac] resumed at env step {done_steps} from {ckpt_dir}")

    # The env steps on the CPU; the actor runs, and batches arrive, on `device`.
    # The block divides the remaining steps: a Collector would round up to whole batches.
    frames_per_batch = math.gcd(total_steps - done_steps,
                                int(cfg.frames_per_batch or sac_cfg.frames_per_batch))
    collector = make_collector(
        env,
        agent.actor,
        frames_per_batch=frames_per_batch,
        total_frames=total_steps - done_steps,
        device=device,
        init_random_frames=max(0, cfg.random_steps - done_steps),
    )

    def checkpoint(step: int) -> None:
        ckpt_dir.mkdir(parents=True, exist_ok=True)
        tmp = ckpt_dir / "buffer.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        buffer.dumps(str(tmp))
        if (ckpt_dir / "buffer").exists():
            shutil.rmtree(ckpt_dir / "buffer")
        tmp.rename(ckpt_dir / "buffer")
        save_checkpoint(ckpt_dir / "state.pt", {
            "agent": agent.state_dict(), "rng": rng_state(), "done_steps": step,
            "wandb_id": logger.wandb_id, "buffer_capacity": capacity,
        })

    last_eval: dict[str, float] = {}
    side_time = 0.0  # evaluation and checkpoint time, excluded from the training throughput
    start_steps = done_steps
    updates_per_batch = frames_per_batch * sac_cfg.updates_per_step
    start = time.time()
    load_start = machine_load()
    bar = tqdm(total=total_steps, initial=done_steps, desc=f"sac {cfg.env_id}", unit="step",
               dynamic_ncols=True, mininterval=0.5 if sys.stderr.isatty() else 30.0)
    train_metrics = None
    for batch in collector:
        # -- collect: the collector just stepped the env with the current actor.
        with timeit("extend"):
            # The actor's distribution parameters are not part of a transition.
            buffer.extend(batch.reshape(-1).exclude("loc", "scale"))
        prev_steps, done_steps = done_steps, done_steps + batch.numel()
        # -- train the agent on the true reward.
        if done_steps > cfg.random_steps:
            with timeit("update"):
                for _ in range(updates_per_batch):
                    train_metrics = agent.update(buffer.sample())
        bar.update(batch.numel())
        # -- log, evaluate and checkpoint on their schedules.
        if done_steps // cfg.log_every > prev_steps // cfg.log_every:
            metrics = {"time/env_steps_per_s": done_steps / max(time.time() - start, 1e-9)}
            if train_metrics is not None:
                metrics.update({f"train/{k}": v for k, v in train_metrics.items()})
            metrics.update({f"time/{k}": v for k, v in timeit.todict(percall=False).items()})
            logger.log(metrics, done_steps)
        if done_steps // cfg.eval_every > prev_steps // cfg.eval_every or done_steps >= total_steps:
            side_start = time.time()
            with timeit("eval"):
                last_eval, frames = evaluate(eval_env, agent.actor, cfg.eval_episodes,
                                             record_video=cfg.video, video_size=cfg.video_size,
                                             video_frames=cfg.video_frames)
            logger.log(last_eval, done_steps)
            if frames is not None:
                logger.log_video("eval/video", frames, done_steps)
            bar.set_postfix(score=f"{last_eval['eval/score']:.1f}")
            side_time += time.time() - side_start
        if done_steps // cfg.checkpoint_every > prev_steps // cfg.checkpoint_every:
            side_start = time.time()
            with timeit("checkpoint"):
                checkpoint(done_steps)
            side_time += time.time() - side_start
    loop_time = time.time() - start
    bar.close()
    collector.shutdown()
    checkpoint(done_steps)
    summary = {"env_id": cfg.env_id, "seed": cfg.seed, "steps": done_steps,
               "final_score": last_eval.get("eval/score"), "wall_time_s": time.time() - start,
               # Env steps/s of this session's loop (updates included), without the time
               # spent evaluating and checkpointing.
               "train_env_steps_per_s": (done_steps - start_steps) / max(loop_time - side_time, 1e-9),
               "speed": {"load_start": round(load_start, 2), "load_end": round(machine_load(), 2),
                         "cores": os.cpu_count()},
               "run_dir": str(run_dir)}
    folder.finish(summary)  # marks the run finished
    logger.close()
    print(f"[sac] final eval score {summary['final_score']} after {done_steps} steps")
    return summary
