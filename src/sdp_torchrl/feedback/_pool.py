"""The reward model's data set D_RM: recent transitions that feedback queries are drawn from."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, SliceSampler, TensorDictReplayBuffer

from sdp_torchrl.data import TRAJ_KEY

# PEBBLE draws its queries from the agent's most recent 100 episodes (``max_size=100`` in the
# reference code's reward model), so the pool holds ``100 * episode_length`` transitions.
PEBBLE_POOL_EPISODES = 100

REWARD_KEY = ("next", "reward")
DONE_KEY = ("next", "done")
_BASE_KEYS: tuple[NestedKey, ...] = ("observation", "action", REWARD_KEY, DONE_KEY, TRAJ_KEY)


class QueryPool:
    """A FIFO pool of recent transitions from which contiguous query segments are drawn.

    The pool is a TorchRL :class:`~torchrl.data.TensorDictReplayBuffer` over a
    :class:`~torchrl.data.LazyTensorStorage` with a
    :class:`~torchrl.data.replay_buffers.samplers.SliceSampler` keyed on
    ``("collector", "traj_ids")``: a segment is ``segment_length`` consecutive steps of ONE
    trajectory (``strict_length=True`` drops shorter ones). The sampler picks a trajectory
    uniformly, then a start uniformly inside it, which is how PEBBLE's ``get_queries`` draws
    (episode index, then time index). Once the storage wraps, the sampler splits runs at the
    write cursor, so a segment never joins the newest steps to the oldest ones; a trajectory
    that runs across the storage's end (slot ``capacity - 1`` to slot ``0``) stays one run.

    Only the fields the teachers and the reward model need are kept: ``observation``,
    ``action``, ``("next", "reward")`` (the TRUE reward: scripted teachers read it, the
    learner never does), ``("next", "done")``, the trajectory ids, and ``extra_keys``
    (e.g. a simulator state to re-render a clip for a human later).

    The pool lives on the CPU whatever device the agent trains on: its segments go to
    teachers (a browser, a scripted oracle) and to the feedback store on disk, and query
    selection sends them to the reward model's device itself. Batches from a GPU collector
    are copied here as they arrive.

    Args:
        capacity: number of transitions kept (the oldest are overwritten first). PEBBLE's
            setting is ``100 * episode_length``; see :meth:`for_episodes`.
        segment_length: steps per segment (``T``; PEBBLE and SDP use 50).
        seed: seed of the pool's own random generator (segment draws are reproducible and
            do not consume the global torch RNG).
        extra_keys: further fields of the collector's batches to store and copy into the
            segments under the same keys.

    Examples:
        >>> from tensordict import TensorDict
        >>> import torch
        >>> pool = QueryPool(100, segment_length=5)
        >>> batch = TensorDict({
        ...     "observation": torch.randn(20, 3), "action": torch.randn(20, 2),
        ...     ("next", "reward"): torch.randn(20, 1),
        ...     ("next", "done"): torch.zeros(20, 1, dtype=torch.bool),
        ...     ("collector", "traj_ids"): torch.zeros(20, dtype=torch.long)}, [20])
        >>> pool.extend(batch)
        >>> pool.sample_pairs(4)["segment_0", "observation"].shape
        torch.Size([4, 5, 3])
    """

    def __init__(
        self,
        capacity: int,
        *,
        segment_length: int = 50,
        seed: int = 0,
        extra_keys: Sequence[NestedKey] = (),
    ) -> None:
        if segment_length < 1:
            raise ValueError(f"segment_length must be >= 1, got {segment_length}.")
        if capacity < segment_length:
            raise ValueError(
                f"capacity {capacity} is shorter than one segment ({segment_length} steps).")
        self.capacity = int(capacity)
        self.segment_length = int(segment_length)
        self.extra_keys: tuple[NestedKey, ...] = tuple(extra_keys)
        self._keys = _BASE_KEYS + tuple(k for k in self.extra_keys if k not in _BASE_KEYS)
        self._generator = torch.Generator().manual_seed(seed)
        self._num_written = 0  # rows handed to the writer: its cursor is this % capacity
        self._num_offered = 0  # rows given to extend; above capacity, old data was lost
        self._buffer = TensorDictReplayBuffer(
            # The CPU generator above draws the slices; indices and storage share its device.
            storage=LazyTensorStorage(self.capacity, device="cpu"),
            sampler=SliceSampler(
                slice_len=self.segment_length,
                traj_key=TRAJ_KEY,
                strict_length=True,
                output_layout="batch_time",
            ),
            batch_size=None,
            generator=self._generator,
        )

    @classmethod
    def for_episodes(
        cls,
        episode_length: int,
        num_episodes: int = PEBBLE_POOL_EPISODES,
        *,
        segment_length: int = 50,
        seed: int = 0,
        extra_keys: Sequence[NestedKey] = (),
    ) -> QueryPool:
        """A pool holding the most recent ``num_episodes`` episodes (PEBBLE: 100).

        Args:
            episode_length: steps per episode (1000 in DMControl, 500 in Meta-World).
            num_episodes: episodes kept.
            segment_length: steps per segment.
            seed: seed of the pool's random generator.
            extra_keys: further fields to store (see :class:`QueryPool`).
        """
        return cls(episode_length * num_episodes, segment_length=segment_length, seed=seed,
                   extra_keys=extra_keys)

    # --------------------------------------------------------------------------- writing
    def extend(self, batch: TensorDictBase) -> None:
        """Appends a collector batch (flat, batch ``[N]``, in time order).

        Args:
            batch: transitions with ``observation``, ``action``, ``("next", "reward")``,
                ``("next", "done")``, ``("collector", "traj_ids")`` and the pool's
                ``extra_keys``; other fields are ignored.
        """
        if batch.batch_dims != 1:
            raise ValueError(
                f"QueryPool.extend expects a flat batch [N] in time order, got batch size "
                f"{tuple(batch.batch_size)}. Trajectories must be contiguous along dim 0.")
        present = set(batch.keys(include_nested=True, leaves_only=True))
        missing = [k for k in self._keys if k not in present]
        if missing:
            raise KeyError(f"QueryPool.extend: the batch lacks {missing}; it holds "
                           f"{sorted(map(str, present))}.")
        # to("cpu") is a no-op for CPU tensors, so clone: the pool never aliases the batch.
        data = batch.select(*self._keys).to("cpu").clone()
        if len(data) == 0:
            return
        self._num_offered += len(data)
        if len(data) > self.capacity:
            # Only the newest `capacity` rows would survive; writing more in one call would
            # index the same slot twice.
            data = data[-self.capacity:]
        self._buffer.extend(data)
        self._num_written += len(data)

    # --------------------------------------------------------------------------- reading
    def __len__(self) -> int:
        return len(self._buffer)

    @property
    def num_episodes(self) -> int:
        """Number of trajectories with at least one step in the pool (partial ones included)."""
        if len(self) == 0:
            return 0
        return len(self._runs()[0])

    def _chronological_index(self) -> torch.Tensor:
        """Storage slots from the oldest to the newest stored transition."""
        n = len(self)
        if n < self.capacity:
            return torch.arange(n)
        # A RoundRobinWriter's cursor is the total written modulo capacity: the oldest slot.
        cursor = self._num_written % self.capacity
        return torch.arange(cursor, cursor + n) % self.capacity

    def _runs(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Contiguous runs of one trajectory id, in time order: (traj id, start, length).

        ``start`` is a position in :meth:`_chronological_index`, not a storage slot.
        """
        storage = self._buffer.storage
        ids = storage[self._chronological_index()].get(TRAJ_KEY).reshape(-1)
        values, counts = torch.unique_consecutive(ids, return_counts=True)
        starts = torch.cumsum(counts, 0) - counts
        return values, starts, counts

    def _check_sampleable(self) -> None:
        if len(self) == 0:
            raise RuntimeError("QueryPool is empty: extend it with collected transitions first.")
        _, _, lengths = self._runs()
        if int(lengths.max()) < self.segment_length:
            raise RuntimeError(
                f"QueryPool holds no trajectory as long as one segment: the longest has "
                f"{int(lengths.max())} steps, segment_length is {self.segment_length}. "
                "Collect more steps (or whole episodes) before querying.")

    def sample_segments(self, n: int) -> TensorDict:
        """Draws ``n`` segments of ``T = segment_length`` consecutive steps.

        Args:
            n: number of segments.

        Returns:
            A TensorDict of batch ``[n, T]`` with ``observation``, ``action``, ``reward``
            (``[n, T, 1]``, the true reward from ``("next", "reward")``), ``index``
            (``[n, T]`` int64 storage slots) and the pool's ``extra_keys``.
        """
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}.")
        self._check_sampleable()
        T = self.segment_length
        sample = self._buffer.sample(n * T)
        if tuple(sample.batch_size) != (n, T):  # the batch_time layout gives [n, T]
            sample = sample.reshape(n, T)
        out = TensorDict(
            {
                "observation": sample.get("observation"),
                "action": sample.get("action"),
                "reward": sample.get(REWARD_KEY),
                "index": sample.get("index").reshape(n, T).to(torch.int64),
            },
            batch_size=[n, T],
        )
        for key in self.extra_keys:
            out.set(key, sample.get(key))
        return out

    def sample_pairs(self, n: int) -> TensorDict:
        """Draws ``n`` preference queries: two independent segments each.

        Args:
            n: number of pairs.

        Returns:
            A TensorDict of batch ``[n]`` with sub-TensorDicts ``segment_0`` and ``segment_1``
            of batch ``[n, T]`` (layout of :meth:`sample_segments`).
        """
        return TensorDict(
            {"segment_0": self.sample_segments(n), "segment_1": self.sample_segments(n)},
            batch_size=[n],
        )

    def episode_returns(self, last: int = 10) -> list[float]:
        """True returns of the most recent complete episodes in the pool (oldest first).

        An episode is complete when its last stored step has ``done`` set and its first step
        is still stored; once the pool has wrapped, the oldest trajectory may have lost its
        beginning, so it is never counted. Scripted teachers use these returns for their
        adaptive thresholds (e.g. the "equal" and "skip" margins of B-Pref).

        Args:
            last: at most this many episodes, the newest ones.
        """
        if len(self) == 0 or last <= 0:
            return []
        data = self._buffer.storage[self._chronological_index()]
        values, starts, lengths = self._runs()
        reward = data.get(REWARD_KEY).reshape(len(data), -1).sum(-1).to(torch.float64)
        done = data.get(DONE_KEY).reshape(len(data), -1).any(-1)
        run_id = torch.repeat_interleave(torch.arange(len(values)), lengths)
        returns = torch.zeros(len(values), dtype=torch.float64).index_add_(0, run_id, reward)
        complete = done[starts + lengths - 1]
        if self._num_offered > self.capacity:
            complete[0] = False  # possibly overwritten at its start
        return returns[complete][-last:].tolist()


def _pool_state(pool: QueryPool) -> dict:
    return {"num_written": pool._num_written, "num_offered": pool._num_offered,
            "generator": pool._generator.get_state()}


def dump_pool(pool: QueryPool, path) -> None:
    """Writes the pool's transitions, counters and RNG state under ``path`` (a folder)."""
    from pathlib import Path

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    pool._buffer.dumps(str(path / "buffer"))
    torch.save(_pool_state(pool), path / "state.pt")


def load_pool(pool: QueryPool, path) -> None:
    """Restores a pool written by :func:`dump_pool` into ``pool`` (same capacity)."""
    from pathlib import Path

    path = Path(path)
    pool._buffer.loads(str(path / "buffer"))
    state = torch.load(path / "state.pt", map_location="cpu", weights_only=False)
    pool._num_written, pool._num_offered = state["num_written"], state["num_offered"]
    pool._generator.set_state(state["generator"])
