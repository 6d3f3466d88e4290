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
        learning_start: the env step where the learning window starts (random steps plus
            exploration, ``FeedbackConfig.run_length``); 0 for a run that records none.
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
    learning_start: int = 0

    @property
    def arm(self) -> tuple:
        """What a table groups seeds by: ``(method, feedback, sdp)``, with the variant
        appended for ablation runs."""
        base = (self.method, self.feedback, self.sdp)
        return (*base, self.variant) if self.variant else base


def read_run(run_dir: str | Path) -> RunRecord:
    """Reads one run folder (``config.yaml`` and ``metrics.csv``, as every recipe writes).

    A ``recipes/transfer.py`` folder keeps its target run's ``metrics.csv`` in ``target/``;
    its record is PEBBLE (or SDP + PEBBLE) with preferences on the pair's target task.

    Raises:
        FileNotFoundError: if the folder holds no ``config.yaml`` or ``metrics.csv``.
        ValueError: if the run logged no ``eval/score``.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").exists():
        raise FileNotFoundError(f"{run_dir} holds no config.yaml; is it a recipe's run folder?")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    transfer = "pair" in cfg
    metrics_dir = run_dir / "target" if transfer else run_dir
    if not (metrics_dir / "metrics.csv").exists():
        raise FileNotFoundError(f"{metrics_dir} holds no metrics.csv; has the run started?")
    metrics = read_metrics(metrics_dir)
    if "eval/score" not in metrics:
        raise ValueError(f"{metrics_dir}/metrics.csv has no eval/score rows yet.")
    steps, scores = metrics["eval/score"]
    if transfer:
        cfg = {**cfg, "env_id": cfg["pairs"][cfg["pair"]]["target_env_id"],
               "method": "pebble", "feedback": "preference"}
    oracle = "feedback" not in cfg  # recipes/sac.py: SAC on the true reward
    return RunRecord(
        run_dir=run_dir, env_id=cfg["env_id"],
        method="sac" if oracle else cfg.get("method", "pebble"),
        feedback="oracle" if oracle else cfg["feedback"],
        sdp=bool(cfg.get("sdp", False)), seed=int(cfg["seed"]),
        steps=steps, scores=scores, finished=(run_dir / "summary.json").exists(),
        variant=str(cfg.get("variant_name") or ""), learning_start=_learning_start(cfg))


def _learning_start(cfg: dict) -> int:
    """Random steps plus exploration of a feedback run (its resolved feedback config; runs
    written before the config had groups keep the fields flat); 0 for the SAC oracle."""
    fb = cfg.get("resolved_feedback") or {}
    schedule = fb.get("schedule", fb)
    return int(schedule.get("random_steps", 0) or 0) + int(schedule.get("unsup_steps", 0) or 0)


def load_runs(root: str | Path, *, finished_only: bool = True) -> list[RunRecord]:
    """Every run folder under ``root`` (any depth), sorted by path.

    Folders without an evaluation yet are left out; so are unfinished runs unless
    ``finished_only=False``, and run folders inside another run's folder: they are its
    stages (the transfer recipe's prior-task SAC run in ``prior_sac/``).
    """
    folders = {config.parent for config in Path(root).rglob("config.yaml")}
    runs = []
    for run_dir in sorted(folders):
        if any(parent in folders for parent in run_dir.parents):
            continue
        try:
            record = read_run(run_dir)
        except (FileNotFoundError, ValueError):
            continue
        if record.finished or not finished_only:
            runs.append(record)
    return runs
