"""Reading finished (and unfinished) runs back from their folders."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from sdp_torchrl.training import read_metrics


@dataclass(frozen=True)
class RunRecord:
    """One run's identity and evaluation curve.

    Attributes:
        run_dir: the run's folder.
        env_id: the task.
        method: ``pebble``, ``rune``, ``surf``, ``mrn``, ``deep_tamer`` or ``sac``.
        feedback: ``preference``, ``scalar`` or ``oracle`` (SAC on the true reward).
        sdp: whether SDP's phases ran.
        seed: the run's seed.
        steps: env steps of the evaluations.
        scores: evaluation scores (return, or success rate in % for Meta-World).
        finished: the run wrote its ``summary.json``.
        variant: the ablation variant (an experiment config's ``variant_name``), or ``""``.
    """

    run_dir: Path
    env_id: str
    method: str
    feedback: str
    sdp: bool
    seed: int
    steps: np.ndarray
    scores: np.ndarray
    finished: bool
    variant: str = ""

    @property
    def arm(self) -> tuple:
        """What a table groups seeds by: ``(method, feedback, sdp)``, with the variant
        appended for ablation runs."""
        base = (self.method, self.feedback, self.sdp)
        return (*base, self.variant) if self.variant else base


def read_run(run_dir: str | Path) -> RunRecord:
    """Reads one run folder (``config.yaml`` and ``metrics.csv``, as every recipe writes).

    Raises:
        FileNotFoundError: if the folder holds no ``config.yaml`` or ``metrics.csv``.
        ValueError: if the run logged no ``eval/score``.
    """
    run_dir = Path(run_dir)
    for name in ("config.yaml", "metrics.csv"):
        if not (run_dir / name).exists():
            raise FileNotFoundError(f"{run_dir} holds no {name}; is it a recipe's run folder?")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    metrics = read_metrics(run_dir)
    if "eval/score" not in metrics:
        raise ValueError(f"{run_dir}/metrics.csv has no eval/score rows yet.")
    steps, scores = metrics["eval/score"]
    oracle = "feedback" not in cfg  # recipes/sac.py: SAC on the true reward
    return RunRecord(
        run_dir=run_dir, env_id=cfg["env_id"],
        method="sac" if oracle else cfg.get("method", "pebble"),
        feedback="oracle" if oracle else cfg["feedback"],
        sdp=bool(cfg.get("sdp", False)), seed=int(cfg["seed"]),
        steps=steps, scores=scores, finished=(run_dir / "summary.json").exists(),
        variant=str(cfg.get("variant_name") or ""))


def load_runs(root: str | Path, *, finished_only: bool = True) -> list[RunRecord]:
    """Every run folder under ``root`` (any depth), sorted by path.

    Folders without an evaluation yet are left out; so are unfinished runs unless
    ``finished_only=False``.
    """
    runs = []
    for config in sorted(Path(root).rglob("config.yaml")):
        run_dir = config.parent
        if not (run_dir / "metrics.csv").exists():
            continue
        try:
            record = read_run(run_dir)
        except ValueError:
            continue
        if record.finished or not finished_only:
            runs.append(record)
    return runs
