"""Checkpoints that are enough to resume a run, written atomically."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def rng_state() -> dict[str, Any]:
    """The Python, numpy and torch RNG states, and the CUDA ones once CUDA is in use (a GPU
    run samples its replay batches and its actions with them)."""
    state = {"python": random.getstate(), "numpy": np.random.get_state(),
             "torch": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restores :func:`rng_state`. CUDA states are restored where the same number of CUDA
    devices is present; a GPU checkpoint resumed on a CPU (or another GPU count) keeps the
    current ones."""
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"].cpu())
    cuda = state.get("torch_cuda")
    if cuda is not None and torch.cuda.is_available() and len(cuda) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all([s.cpu() for s in cuda])


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Saves ``state`` with ``torch.save`` to a temporary file, then renames it over
    ``path``, so that a crash mid-write never leaves a truncated checkpoint.

    Tensors are saved on whatever device they live on; :func:`load_checkpoint` maps them
    to the CPU, so a checkpoint from a GPU run resumes anywhere."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | Path,
                    map_location: str | torch.device | None = "cpu") -> dict[str, Any]:
    """Loads a checkpoint written by :func:`save_checkpoint`, with a clear error if the file
    is missing or unreadable.

    Args:
        path: the file.
        map_location: where its tensors are loaded (default the CPU, which every machine
            has). The ``load_state_dict`` methods of agents, models and optimisers then
            copy them onto their own device, so the run resumes on any device.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No checkpoint at {path}; nothing to resume.")
    try:
        return torch.load(path, map_location=map_location, weights_only=False)
    except Exception as err:  # torch raises several types for a corrupt file
        raise RuntimeError(
            f"Checkpoint {path} could not be read ({type(err).__name__}: {err}). It may be "
            "truncated; delete it to restart the run from scratch."
        ) from err
