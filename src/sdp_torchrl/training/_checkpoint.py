"""Checkpoints that are enough to resume a run, written atomically."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def rng_state() -> dict[str, Any]:
    """The Python, numpy and torch RNG states."""
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def set_rng_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Saves ``state`` with ``torch.save`` to a temporary file, then renames it over
    ``path``, so that a crash mid-write never leaves a truncated checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Loads a checkpoint written by :func:`save_checkpoint`, with a clear error if the file
    is missing or unreadable."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No checkpoint at {path}; nothing to resume.")
    try:
        return torch.load(path, weights_only=False)
    except Exception as err:  # torch raises several types for a corrupt file
        raise RuntimeError(
            f"Checkpoint {path} could not be read ({type(err).__name__}: {err}). It may be "
            "truncated; delete it to restart the run from scratch."
        ) from err
