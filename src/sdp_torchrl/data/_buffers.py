"""The agent's replay buffer, optionally prefilled with pseudo-labelled prior data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler
from torchrl.data.replay_buffers.writers import RoundRobinWriter

from sdp_torchrl.data._suboptimal import TRAJ_KEY, SuboptimalDataset
from sdp_torchrl.utils import resolve_device

PRIOR_KEY = "is_prior"
# Above this many transitions the storage is memory-mapped on disk rather than held in RAM,
# so a 1M-transition buffer of a large robot (quadruped: 78-d observations) fits in 24 GiB
# beside everything else.
MEMMAP_ABOVE = 200_000

WrapPolicy = Literal["overwrite", "keep"]


class KeepPrefixWriter(RoundRobinWriter):
    """Round-robin writes that never overwrite the first ``protected`` slots.

    After the prior data fills slots ``[0, protected)``, online data cycles through
    ``[protected, capacity)``.
    """

    def __init__(self, protected: int) -> None:
        super().__init__()
        self.protected = protected

    def extend(self, data) -> torch.Tensor:
        if self._cursor < self.protected:  # the prefill itself: plain writes
            return super().extend(data)
        n = len(data)
        capacity = self._storage._max_size_along_dim0(batched_data=data)
        span = capacity - self.protected
        pos = torch.arange(self._cursor, self._cursor + n) - self.protected
        index = self.protected + pos % span
        self._cursor = int(self.protected + (pos[-1] + 1) % span)
        self._write_count += n
        self._storage.set(index, data)
        self._mark_update_entities(index)
        return index

    def add(self, data) -> torch.Tensor:
        return self.extend(data.unsqueeze(0))[0]


class AgentReplayBuffer(TensorDictReplayBuffer):
    """SAC's replay buffer with a marker column for prior (sub-optimal) data.

    Every row carries ``is_prior`` (``[1]`` bool): rows from :meth:`prefill` are marked True,
    rows from :meth:`extend` False. Prior trajectories get negative ids in
    ``("collector", "traj_ids")`` (``-(id + 1)``), so they never collide with the collector's
    ids and segment samplers never join prior and online data.

    Data written to a storage with a device (``LazyTensorStorage(device=...)``) is moved
    there first, so CPU-side prior data and collector batches land on a GPU storage alike.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.num_prior = 0
        self._stored_keys: frozenset | None = None  # the storage's fields, read once

    @property
    def device(self) -> torch.device | None:
        """The storage's device (where rows are kept and samples come back), if it has one."""
        device = getattr(self.storage, "device", None)
        return device if isinstance(device, torch.device) else None

    def rows(self) -> TensorDictBase:
        """Every stored row, in storage order (the order written, until a full buffer
        wraps): a view of the storage (no copy), so the
        trainer reads whole columns (trajectory ids, observations, the prior flag) at once.
        The buffer's one read of TorchRL's private ``storage._storage`` (its writer,
        :class:`KeepPrefixWriter`, writes through the storage it is given); the trainer
        and :func:`~sdp_torchrl.rewards.relabel_buffer_` read rows through here."""
        return self.storage._storage[: len(self)]

    def _on_storage_device(self, data: TensorDictBase) -> TensorDictBase:
        device = self.device
        if device is not None and data.device != device:
            data = data.to(device)
        return data

    def prefill(self, dataset: SuboptimalDataset | TensorDictBase) -> torch.Tensor:
        """Writes the prior data first, marked and with its own trajectory ids."""
        if len(self) > 0:
            raise RuntimeError("prefill must come before any other data is added.")
        data = dataset.data if isinstance(dataset, SuboptimalDataset) else dataset
        data = data.clone()  # never write into a dataset's memory-mapped files
        data = self._on_storage_device(data)
        data.set(PRIOR_KEY, torch.ones(*data.batch_size, 1, dtype=torch.bool, device=data.device))
        if TRAJ_KEY in data.keys(True):
            data.set(TRAJ_KEY, -(data.get(TRAJ_KEY) + 1))
        index = super().extend(data)
        self.num_prior = len(data)
        return index

    def loads(self, path: str | Path) -> None:
        """Loads a buffer written by :meth:`dumps`.

        A buffer saved with another capacity (a finished run resumed with more, or fewer,
        steps) goes into this one's first rows, in the order it was written, and new rows
        follow them; one holding more rows than this buffer's capacity is refused.
        """
        storage_dir = Path(path) / "storage"
        meta_file = storage_dir / "storage_metadata.json"
        if not meta_file.exists():
            return super().loads(path)
        saved_len = int(json.loads(meta_file.read_text())["len"])
        saved = TensorDict.load_memmap(storage_dir)
        capacity = self.storage.max_size
        if saved.shape[0] == capacity:
            return super().loads(path)
        if saved_len > capacity:
            raise ValueError(
                f"The buffer in {path} holds {saved_len} rows, more than this buffer's "
                f"capacity {capacity}: they would not fit. Resume with at least as many total "
                "steps as the saved run had taken.")
        writer = json.loads((Path(path) / "writer" / "metadata.json").read_text())
        rows = saved[:saved_len]
        cursor = int(writer.get("cursor", 0))
        if saved_len == saved.shape[0] and cursor:  # a full buffer that wrapped: oldest first
            rows = torch.cat([rows[cursor:], rows[:cursor]])
        self.storage.set(torch.arange(saved_len), self._on_storage_device(rows.clone()))
        self._writer._cursor = saved_len
        self._writer._write_count = int(writer.get("write_count", saved_len))
        self._stored_keys = None

    def extend(self, data: TensorDictBase, *args, **kwargs) -> torch.Tensor:
        """Adds online transitions (marked ``is_prior=False``)."""
        data = self._on_storage_device(data)
        if PRIOR_KEY not in data.keys():
            data = data.clone(False)
            data.set(PRIOR_KEY, torch.zeros(*data.batch_size, 1, dtype=torch.bool,
                                            device=data.device))
        if len(self) > 0:
            # The storage's fields are fixed once it exists: list them once, not per step.
            if self._stored_keys is None:
                self._stored_keys = frozenset(self.rows().keys(True, True))
            missing = sorted(str(k) for k in self._stored_keys - set(data.keys(True, True)))
            if missing:
                raise ValueError(
                    f"New transitions lack {missing}, which the buffer's rows hold. Online "
                    "data must carry the same fields as the prior data: add a LearnedReward "
                    "transform to the env (or exclude those fields from the prior data).")
        return super().extend(data, *args, **kwargs)


def make_agent_buffer(
    capacity: int,
    batch_size: int,
    *,
    prefill: SuboptimalDataset | TensorDictBase | None = None,
    on_wrap: WrapPolicy = "overwrite",
    scratch_dir: str | Path | None = None,
    memmap: bool | None = None,
    transform=None,
    device: str | torch.device | None = None,
) -> AgentReplayBuffer:
    """The agent's uniform replay buffer, optionally started with prior data (SDP phase 2).

    Args:
        capacity: total transitions kept, prior data included.
        batch_size: transitions per ``sample()``.
        prefill: pseudo-labelled prior data to start the buffer with (``D_agent <- D_sub``).
        on_wrap: what happens to the prior data once the buffer is full. ``"overwrite"``
            (default, what the reference code's FIFO buffer does): the prior data is the
            oldest and goes first. ``"keep"``: the prior rows are never overwritten; online
            data cycles through the remaining ``capacity - len(prefill)`` slots. The paper's
            runs never wrap (capacity = training steps), so both match it there.
        scratch_dir: where memory-mapped storage lives (a temporary folder if None).
        memmap: force memory-mapped (True) or in-RAM (False) storage; by default memmap is
            used above ``MEMMAP_ABOVE`` transitions.
        transform: an optional buffer transform, e.g. :class:`~sdp_torchrl.rewards.LearnedReward`
            to label each sampled batch lazily.
        device: where the rows live and samples come back
            (:func:`~sdp_torchrl.utils.resolve_device`; None: torch's default device, the CPU unless set). Memory-mapped
            storage is CPU-only, so another device always gets in-memory storage on it (a
            1M-transition buffer of the largest task takes well under 1 GiB of GPU memory).
            Indices are drawn on the storage's device with torch's default generator there.

    Examples:
        >>> buffer = make_agent_buffer(1000, 32)
        >>> buffer.num_prior
        0
    """
    num_prior = 0 if prefill is None else len(prefill)
    if num_prior >= capacity and on_wrap == "keep":
        raise ValueError(f"capacity {capacity} leaves no room for online data after "
                         f"{num_prior} prior transitions; raise the capacity.")
    device = resolve_device(device)
    on_cpu = device.type == "cpu"
    if memmap and not on_cpu:
        raise ValueError(f"memmap=True keeps the buffer on the CPU; it cannot live on {device}. "
                         "Pass memmap=None (in-memory storage on the device) or device='cpu'.")
    # MEMMAP_ABOVE guards CPU RAM; a device buffer is held in that device's memory.
    use_memmap = (capacity > MEMMAP_ABOVE and on_cpu) if memmap is None else memmap
    if use_memmap:
        storage = LazyMemmapStorage(capacity, scratch_dir=None if scratch_dir is None else str(scratch_dir))
    else:
        storage = LazyTensorStorage(capacity, device=device)
    writer = KeepPrefixWriter(num_prior) if on_wrap == "keep" else RoundRobinWriter()
    buffer = AgentReplayBuffer(storage=storage, sampler=RandomSampler(), writer=writer,
                               batch_size=batch_size, transform=transform)
    if prefill is not None:
        buffer.prefill(prefill)
    return buffer
