"""The trainer's checkpoint folder: ``state.pt``, the agent buffer and the query pool,
swapped in whole so that a complete checkpoint exists at every instant."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from sdp_torchrl.data import AgentReplayBuffer
from sdp_torchrl.feedback import QueryPool, dump_pool, load_pool
from sdp_torchrl.training import load_checkpoint, save_checkpoint

STATE_FILE = "state.pt"


def write_checkpoint(folder: str | Path, state: dict[str, Any], buffer: AgentReplayBuffer,
                     pool: QueryPool) -> None:
    """Writes ``state`` (tensors and plain values), the buffer and the pool to ``folder``.

    Everything goes to ``folder.tmp`` first; the old checkpoint moves to ``folder.old``,
    the new one into place, and only then is the old one removed. A crash at any point
    leaves a complete checkpoint: :func:`read_checkpoint` takes ``folder.old`` when the
    process died between the two renames.
    """
    folder = Path(folder)
    tmp, old = folder.with_name(folder.name + ".tmp"), folder.with_name(folder.name + ".old")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    buffer.dumps(str(tmp / "buffer"))
    dump_pool(pool, tmp / "pool")
    save_checkpoint(tmp / STATE_FILE, state)
    shutil.rmtree(old, ignore_errors=True)
    if folder.exists():
        folder.rename(old)
    tmp.rename(folder)
    shutil.rmtree(old, ignore_errors=True)


def read_checkpoint(folder: str | Path, buffer: AgentReplayBuffer,
                    pool: QueryPool) -> dict[str, Any] | None:
    """Loads the buffer and the pool from ``folder`` and returns its state; None if there
    is no complete checkpoint (nothing is loaded then)."""
    folder = Path(folder)
    old = folder.with_name(folder.name + ".old")
    if not (folder / STATE_FILE).exists() and (old / STATE_FILE).exists():
        old.rename(folder)  # the process died between the two renames
    if not (folder / STATE_FILE).exists():
        return None
    state = load_checkpoint(folder / STATE_FILE)
    buffer.loads(str(folder / "buffer"))
    load_pool(pool, folder / "pool")
    return state
