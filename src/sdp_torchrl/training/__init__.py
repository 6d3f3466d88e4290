"""Pieces every training recipe shares: logging, evaluation, checkpoints, collectors, and the
run folder (finished runs, ``config.yaml``, reuse, ``summary.json``)."""

from sdp_torchrl.training._checkpoint import (
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from sdp_torchrl.training._collect import make_collector
from sdp_torchrl.training._evaluation import evaluate
from sdp_torchrl.training._logging import WANDB_MODES, RunLogger, read_metrics
from sdp_torchrl.training._reuse import (
    code_commit,
    code_version,
    config_key,
    copy_finished_run,
    find_finished_run,
)
from sdp_torchrl.training._run_folder import RunFolder
from sdp_torchrl.training._speed import busy_warning, machine_load, phase_steps, speed_record

__all__ = [
    "WANDB_MODES",
    "RunFolder",
    "RunLogger",
    "busy_warning",
    "code_commit",
    "code_version",
    "config_key",
    "copy_finished_run",
    "evaluate",
    "find_finished_run",
    "load_checkpoint",
    "machine_load",
    "make_collector",
    "phase_steps",
    "read_metrics",
    "rng_state",
    "save_checkpoint",
    "set_rng_state",
    "speed_record",
]
