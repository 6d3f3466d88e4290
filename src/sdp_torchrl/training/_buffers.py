"""The agent's replay buffer."""

from __future__ import annotations

from pathlib import Path

from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler

# Above this many transitions the storage is memory-mapped on disk rather than held in RAM,
# so a 1M-transition buffer of a large robot fits next to everything else in 24 GiB.
MEMMAP_ABOVE = 200_000


def make_replay_buffer(
    capacity: int,
    batch_size: int,
    *,
    scratch_dir: str | Path | None = None,
    memmap: bool | None = None,
) -> TensorDictReplayBuffer:
    """A uniform replay buffer of transitions.

    Args:
        capacity: transitions kept; the oldest are overwritten first.
        batch_size: transitions per :meth:`sample`.
        scratch_dir: where memory-mapped storage lives (a temporary folder if None).
        memmap: force memory-mapped (True) or in-RAM (False) storage; by default memmap is
            used above ``MEMMAP_ABOVE`` transitions.
    """
    use_memmap = capacity > MEMMAP_ABOVE if memmap is None else memmap
    if use_memmap:
        storage = LazyMemmapStorage(capacity, scratch_dir=None if scratch_dir is None else str(scratch_dir))
    else:
        storage = LazyTensorStorage(capacity)
    return TensorDictReplayBuffer(storage=storage, sampler=RandomSampler(), batch_size=batch_size)
