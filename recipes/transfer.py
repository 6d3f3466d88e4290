"""Transfer: SDP + PEBBLE with sub-optimal data from a related task (``sec:Transfer_exp``).

Run::

    python recipes/transfer.py pair=walker scale=cpu        # walker-stand -> walker-walk
    python recipes/transfer.py pair=quadruped scale=paper   # quadruped-walk -> quadruped-run
    python recipes/transfer.py pair=drawer sdp=false        # drawer-open -> door-open, PEBBLE
    python recipes/transfer.py pair=quadruped scale=paper device=cuda

Four stages, each skipped when its output exists (re-running the same command resumes):

1. train a partial SAC policy on the prior task (``recipes/sac.py`` with the paper's step
   count: walker-stand 5 000 steps, ~194 return; quadruped-walk 100 000, ~184; drawer-open
   50 000, ~14% success; each ~15-20% of a fully trained policy);
2. export its actor as a policy checkpoint (:func:`~sdp_torchrl.data.export_policy`);
3. collect ``num_transitions`` transitions of that policy on the prior task;
4. SDP + PEBBLE (or PEBBLE) on the target task, with those transitions as D_sub in place of
   the random steps (the paper used no random-policy data here).

Stages 1-3 write to ``prior_dir`` (default: the run folder). Arms of one seed that name
the same ``prior_dir`` share the prior policy and its data, which also pairs them: the
first arm trains it while the others wait, then read it.

``data=target`` skips stages 1-3: the target run takes ``num_transitions`` random-policy
steps on the target task as D_sub instead, on the same schedule. That is
``fig:transfer_exp``'s other curve, SDP with target-task data::

    python recipes/transfer.py pair=walker data=target
"""

from __future__ import annotations

import errno
import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.data import SuboptimalDataset, collect_suboptimal, export_policy
from sdp_torchrl.loop import HumanInTheLoopTrainer, build_parts, feedback_preset
from sdp_torchrl.recipes import (
    print_config_notes,
    register_resolvers,
    resolved_config,
    run_sac,
    set_fields,
)
from sdp_torchrl.training import RunFolder, RunLogger
from sdp_torchrl.utils import resolve_device

try:
    import fcntl
except ImportError:  # Windows: no locking; arms sharing a prior_dir must not overlap in time
    fcntl = None

register_resolvers()
_CONFIGS = Path(__file__).resolve().parent / "configs"


def train_prior_policy(cfg: DictConfig, pair: DictConfig, run_dir: Path) -> dict[str, Any]:
    """Stage 1: the partial SAC policy on the prior task (``recipes/sac.py``'s run, which
    skips a finished run)."""
    sac_cfg = OmegaConf.load(_CONFIGS / "sac.yaml")
    del sac_cfg["hydra"]
    sac_cfg.merge_with({
        "env_id": pair.prior_env_id, "seed": cfg.seed, "scale": cfg.scale,
        "experiment": "preference", "total_steps": pair.prior_steps,
        "random_steps": pair.prior_random_steps, "eval_every": cfg.eval_every,
        "eval_episodes": cfg.eval_episodes, "threads": cfg.threads, "device": cfg.device,
        "sac": set_fields(cfg.prior_sac), "run_dir": str(run_dir), "wandb": cfg.wandb,
    })
    return run_sac(sac_cfg)


def _prior_settings(cfg: DictConfig, pair: DictConfig) -> dict[str, Any]:
    """What stages 1-3 compute from: arms sharing a ``prior_dir`` must agree on all of it."""
    return {"seed": cfg.seed, "scale": cfg.scale, "num_transitions": cfg.num_transitions,
            "eval_every": cfg.eval_every, "eval_episodes": cfg.eval_episodes,
            "threads": cfg.threads, "device": cfg.device,
            "prior_sac": set_fields(cfg.prior_sac),
            **{k: pair[k] for k in ("prior_env_id", "prior_steps", "prior_random_steps")}}


@contextmanager
def _claimed(prior_dir: Path, settings: dict[str, Any]) -> Iterator[None]:
    """Holds ``prior_dir`` for stages 1-3: another arm sharing it waits here until they are
    done, and a folder made with other settings is refused rather than silently shared."""
    prior_dir.mkdir(parents=True, exist_ok=True)
    with open(prior_dir / ".lock", "w") as lock:
        if fcntl is not None:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX)
            except OSError as error:
                if error.errno not in (errno.ENOSYS, errno.ENOLCK, errno.EOPNOTSUPP):
                    raise
                raise OSError(
                    f"{prior_dir} lies on a filesystem without file locks, so arms cannot "
                    "safely share it; give each arm its own prior_dir (or prior_dir=null) "
                    "or move it to a local disk.") from error
        record = prior_dir / "prior_settings.json"
        if record.exists():
            made = json.loads(record.read_text())
            if made != json.loads(json.dumps(settings)):
                raise ValueError(
                    f"prior_dir {prior_dir} holds a prior policy made with other settings "
                    f"({made}, this run: {settings}); give this run its own prior_dir.")
        else:
            record.write_text(json.dumps(settings, indent=2))
        yield


def prior_task_data(cfg: DictConfig, pair: DictConfig,
                    prior_dir: Path) -> tuple[SuboptimalDataset, dict[str, Any]]:
    """Stages 1-3 in ``prior_dir``: the prior task's partial policy and ``num_transitions``
    of its transitions (each stage skipped when its output exists); returns the data and
    the prior SAC run's summary."""
    with _claimed(prior_dir, _prior_settings(cfg, pair)):
        return _prior_stages(cfg, pair, prior_dir)


def _prior_stages(cfg: DictConfig, pair: DictConfig,
                  run_dir: Path) -> tuple[SuboptimalDataset, dict[str, Any]]:
    # -- 1. partial policy on the prior task
    prior = train_prior_policy(cfg, pair, run_dir / "prior_sac")
    print(f"[transfer] prior {pair.prior_env_id}: score {prior['final_score']} after "
          f"{prior['steps']} steps (paper: ~{pair.paper_prior_score})")
    # -- 2. its actor as a policy checkpoint
    policy_path = run_dir / "prior_policy.pt"
    if not policy_path.exists():
        prior_sac = sac_preset(pair.prior_env_id, "preference", cfg.scale).override(
            **set_fields(cfg.prior_sac))
        export_policy(policy_path, run_dir / "prior_sac", pair.prior_env_id, prior_sac)
    # -- 3. its transitions on the prior task: the target run's D_sub
    data_path = run_dir / "prior_data"
    if data_path.exists():
        return SuboptimalDataset.load(data_path), prior
    return collect_suboptimal(pair.prior_env_id, cfg.num_transitions, policy=str(policy_path),
                              seed=cfg.seed, path=data_path, progress=cfg.progress,
                              device=cfg.device), prior


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs the four stages for ``cfg.pair``; returns the target run's summary."""
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    device = resolve_device(cfg.device)  # device=cuda without a GPU fails here, first
    if cfg.data not in ("prior", "target"):
        raise ValueError(f"data must be 'prior' or 'target', not {cfg.data!r}.")
    pair = cfg.pairs[cfg.pair]
    folder = RunFolder(cfg.run_dir, "transfer")
    run_dir = folder.path
    prior_dir = Path(cfg.prior_dir) if cfg.prior_dir else run_dir

    # The target run's configs, checked against a run already in the folder and written
    # first so that the folder is a run folder from its start (readers then take prior_sac/
    # for a stage of it). D_sub holds num_transitions rows either way (with prior data, the
    # random steps are not taken).
    sac_cfg = sac_preset(pair.target_env_id, "preference", cfg.scale).override(**set_fields(cfg.sac))
    fb_cfg = feedback_preset(pair.target_env_id, sdp=cfg.sdp, scale=cfg.scale, transfer=True)
    fb_cfg = fb_cfg.override(schedule={"random_steps": cfg.num_transitions})
    fb_cfg = fb_cfg.override(**set_fields(cfg.fb))
    resolved = resolved_config(cfg, device, sac_cfg, fb_cfg)
    resolved["prior_data"] = None if cfg.data == "target" else {
        "path": str(prior_dir / "prior_data"), "env_id": pair.prior_env_id,
        "count": cfg.num_transitions, "policy": str(prior_dir / "prior_policy.pt")}
    # Only its length, threads and device may change on a resume (RunFolder.ALWAYS_RESUMABLE).
    folder.check_same_settings(resolved)
    if (summary := folder.finished()) is not None:
        return summary
    folder.write_config(resolved)
    print_config_notes("transfer", (sac_cfg.note, fb_cfg.note),
                       {"sac": set_fields(cfg.sac), "fb": set_fields(cfg.fb)})

    # -- 1-3. D_sub: the prior task's partial policy (data=prior), or none (data=target:
    # the target run's own random steps, as many as the prior data would have been)
    prior_data, prior = None, None
    if cfg.data == "prior":
        prior_data, prior = prior_task_data(cfg, pair, prior_dir)

    # -- 4. SDP + PEBBLE on the target (resumes from target/checkpoint)
    target_dir = run_dir / "target"
    target_dir.mkdir(parents=True, exist_ok=True)
    logger = RunLogger(target_dir, resolved, wandb_mode=cfg.wandb.mode, project=cfg.wandb.project)
    parts = build_parts(pair.target_env_id, sac_cfg, fb_cfg, target_dir, seed=cfg.seed,
                        prior_data=prior_data, device=device)
    trainer = HumanInTheLoopTrainer(parts, sac_cfg, fb_cfg, target_dir, logger,
                                    eval_every=cfg.eval_every, eval_episodes=cfg.eval_episodes,
                                    progress=cfg.progress)
    summary = trainer.train()
    logger.close()
    summary.update({"pair": cfg.pair, "prior_env_id": pair.prior_env_id,
                    "target_env_id": pair.target_env_id, "sdp": cfg.sdp, "seed": cfg.seed,
                    "data": cfg.data,
                    "prior_score": None if prior is None else prior["final_score"],
                    "paper_prior_score": pair.paper_prior_score, "run_dir": str(run_dir)})
    folder.finish(summary)  # marks the run finished
    print(f"[transfer] {pair.prior_env_id} -> {pair.target_env_id}: final eval score "
          f"{summary['final_score']:.1f} with {summary['labels']} labels")
    return summary


@hydra.main(config_path="configs", config_name="transfer", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
