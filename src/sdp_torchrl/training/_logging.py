"""Run logging: a CSV that is always written, and wandb (offline unless asked)."""

from __future__ import annotations

import csv
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

WANDB_MODES = ("offline", "online", "disabled")


def _as_float(value: Any) -> float:
    if isinstance(value, torch.Tensor):
        return float(value.detach().float().mean())
    return float(value)


class RunLogger:
    """Logs scalar metrics to ``metrics.csv`` and to wandb through TorchRL's ``WandbLogger``.

    The CSV is long-format (``step,key,value,wall_time``) so that new metric names never
    break its header, rows are flushed as they are written (nothing lost on a crash), and a
    resumed run appends to the same file. Metric names follow the library's families:
    ``train/``, ``eval/``, ``time/``, ``feedback/``, ``reward_model/``.

    Args:
        run_dir: the run's folder; the CSV is ``run_dir/metrics.csv``.
        config: the resolved config, stored with the wandb run.
        wandb_mode: ``"offline"`` (default: written under ``run_dir/wandb``, sync later with
            ``wandb sync``), ``"online"`` or ``"disabled"``.
        project: the wandb project.
        name: the wandb run name.
        resume_id: a wandb run id to continue.
    """

    def __init__(
        self,
        run_dir: str | Path,
        config: Mapping[str, Any] | None = None,
        *,
        wandb_mode: str = "offline",
        project: str = "sdp_torchrl",
        name: str | None = None,
        resume_id: str | None = None,
    ) -> None:
        if wandb_mode not in WANDB_MODES:
            raise ValueError(f"wandb_mode must be one of {WANDB_MODES}, got {wandb_mode!r}")
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.run_dir / "metrics.csv"
        new = not self.csv_path.exists()
        self._file = open(self.csv_path, "a", newline="")
        self._csv = csv.writer(self._file)
        if new:
            self._csv.writerow(["step", "key", "value", "wall_time"])
            self._file.flush()
        self.wandb = None
        self._step = 0  # the last step logged: a figure drawn at the end is logged there
        if wandb_mode != "disabled":
            from torchrl.record.loggers import WandbLogger

            self.wandb = WandbLogger(
                exp_name=name or self.run_dir.name,
                offline=wandb_mode == "offline",
                save_dir=str(self.run_dir),
                project=project,
                id=resume_id,
                resume="allow",
                config=dict(config or {}),
                log_env_packages=False,
            )

    @property
    def wandb_id(self) -> str | None:
        return None if self.wandb is None else self.wandb.experiment.id

    def log(self, metrics: Mapping[str, Any], step: int) -> None:
        """Writes scalars (floats or tensors, averaged) at env step ``step``."""
        now = time.time()
        values = {k: _as_float(v) for k, v in metrics.items()}
        for key, value in values.items():
            self._csv.writerow([step, key, f"{value:.6g}", f"{now:.3f}"])
        self._file.flush()
        self._step = max(self._step, int(step))
        if self.wandb is not None:
            self.wandb.experiment.log(values, step=step)

    def log_image(self, key: str, path: str | Path) -> Path:
        """Logs the image file ``path`` (the run's ``curve.png``) to wandb at the last step
        logged, where a synced run shows it beside its metrics; returns ``path``."""
        if self.wandb is not None:
            import wandb

            self.wandb.experiment.log({key: wandb.Image(str(path))}, step=self._step)
        return Path(path)

    def log_video(self, key: str, frames: np.ndarray, step: int, fps: int = 25) -> Path:
        """Writes ``frames`` ``(T, H, W, 3)`` uint8 as an mp4 under ``run_dir/videos`` and to
        wandb; returns the file's path."""
        import imageio.v2 as imageio

        path = self.run_dir / "videos" / f"{key.replace('/', '_')}_{step:08d}.mp4"
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimwrite(path, list(frames), fps=fps, macro_block_size=1)
        if self.wandb is not None:
            import wandb

            self.wandb.experiment.log({key: wandb.Video(str(path), format="mp4")}, step=step)
        return path

    def close(self) -> None:
        self._file.close()
        if self.wandb is not None:
            self.wandb.experiment.finish()


def read_metrics(run_dir: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Reads a run's ``metrics.csv`` back as ``{key: (steps, values)}``.

    Rows repeated by a resumed run (the same key at the same step) keep the last value.
    """
    rows: dict[str, dict[int, float]] = {}
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        for row in csv.DictReader(f):
            rows.setdefault(row["key"], {})[int(row["step"])] = float(row["value"])
    out = {}
    for key, by_step in rows.items():
        steps = np.array(sorted(by_step))
        out[key] = (steps, np.array([by_step[s] for s in steps]))
    return out
