"""Pieces every training recipe shares: logging, evaluation, checkpoints, buffers."""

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
    code_version,
    config_key,
    copy_finished_run,
    find_finished_run,
)

__all__ = [
    "WANDB_MODES",
    "RunLogger",
    "code_version",
    "config_key",
    "copy_finished_run",
    "evaluate",
    "find_finished_run",
    "load_checkpoint",
    "make_collector",
    "read_metrics",
    "rng_state",
    "save_checkpoint",
    "set_rng_state",
]
