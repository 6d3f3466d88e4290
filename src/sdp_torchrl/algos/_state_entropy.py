"""PEBBLE's unsupervised exploration: a k-NN state-entropy intrinsic reward."""

from __future__ import annotations

import torch


class RunningMeanStd:
    """Running mean and variance merged batch by batch (Chan et al.'s parallel update).

    The PEBBLE reference updates the mean as ``mean + delta + n/N``; the correct update,
    used here, is ``mean + delta * n / N``.
    """

    def __init__(self, eps: float = 1e-4) -> None:
        self.mean, self.var, self.count = 0.0, 1.0, eps

    def update(self, x: torch.Tensor) -> None:
        n = x.numel()
        if n == 0:
            return
        batch_mean, batch_var = float(x.mean()), float(x.var(unbiased=False))
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + batch_var * n + delta ** 2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    @property
    def std(self) -> float:
        return self.var ** 0.5


class StateEntropyBonus:
    """Intrinsic reward = distance from s' to its k-th nearest neighbour among stored states,
    divided by a running std (PEBBLE, after Liu & Abbeel's APT; k = 5).

    Args:
        k: the neighbour rank.
        chunk_size: stored states compared per distance block (bounds memory).
    """

    def __init__(self, k: int = 5, chunk_size: int = 16_384) -> None:
        self.k = k
        self.chunk_size = chunk_size
        self.stats = RunningMeanStd()

    @torch.no_grad()
    def knn_distance(self, states: torch.Tensor, stored: torch.Tensor) -> torch.Tensor:
        """The k-th smallest distance from each of ``states`` ``[B, d]`` to ``stored``
        ``[N, d]``, ``[B]``. The nearest "neighbour" of a stored state is itself at distance
        0, so, as in the reference, the (k+1)-th smallest is used."""
        best = None
        for start in range(0, stored.shape[0], self.chunk_size):
            dist = torch.cdist(states, stored[start:start + self.chunk_size])
            best = dist if best is None else torch.cat([best, dist], dim=1)
            keep = min(self.k + 1, best.shape[1])
            best = best.topk(keep, dim=1, largest=False).values
        return best[:, min(self.k, best.shape[1] - 1)]

    @torch.no_grad()
    def __call__(self, next_states: torch.Tensor, stored: torch.Tensor) -> torch.Tensor:
        """Normalised intrinsic reward ``[B, 1]``; updates the running std."""
        return self.normalise(self.knn_distance(next_states, stored))

    @torch.no_grad()
    def normalise(self, distance: torch.Tensor) -> torch.Tensor:
        """``distance`` ``[B]`` (k-th neighbour distances) as the reward ``[B, 1]``, over the
        running std after this batch joins it."""
        self.stats.update(distance)
        return (distance / max(self.stats.std, 1e-8)).unsqueeze(-1)


class StoredNeighbours:
    """Every stored state's ``k + 1`` smallest distances to the stored states (its own 0
    among them), kept up to date as states are appended.

    PEBBLE's bonus for a sampled stored state is then a lookup by row instead of a search:
    the same distances as :meth:`StateEntropyBonus.knn_distance` over the same stored
    states (to ``torch.cdist``'s rounding), at the cost of one ``m x N`` distance block per
    ``m`` appended states rather than ``B x N`` per update. Rows are never replaced, so it
    serves a buffer that has not wrapped.

    Args:
        k: the neighbour rank (the ``(k+1)``-th smallest distance is the bonus).
        block_pairs: distances computed per block (bounds memory: 4M floats = 16 MB).
    """

    def __init__(self, k: int = 5, block_pairs: int = 1 << 22) -> None:
        self.k = k
        self.block_pairs = block_pairs
        self._states: torch.Tensor | None = None  # [capacity, d], the first len(self) used
        self._best: torch.Tensor | None = None  # [capacity, k + 1], ascending, inf-padded
        self._len = 0

    def __len__(self) -> int:
        return self._len

    def _grow(self, states: torch.Tensor) -> None:
        need = self._len + states.shape[0]
        if self._states is not None and need <= self._states.shape[0]:
            return
        capacity = max(need, 2 * (0 if self._states is None else self._states.shape[0]))
        grown_states = states.new_empty(capacity, states.shape[1])
        grown_best = states.new_full((capacity, self.k + 1), float("inf"))
        if self._states is not None:
            grown_states[: self._len] = self._states[: self._len]
            grown_best[: self._len] = self._best[: self._len]
        self._states, self._best = grown_states, grown_best

    @torch.no_grad()
    def extend(self, states: torch.Tensor) -> None:
        """Appends ``states`` ``[m, d]``: their own neighbours among all stored states, and
        theirs among the old rows' nearest."""
        if states.shape[0] == 0:
            return
        self._grow(states)
        old, total = self._len, self._len + states.shape[0]
        self._states[old:total] = states
        everything, best = self._states[:total], self._best
        rows_per_block = max(1, self.block_pairs // total)
        for start in range(old, total, rows_per_block):
            stop = min(start + rows_per_block, total)
            # A few new rows against many: the direct per-pair form is ~6x faster than
            # cdist's matrix-product expansion, which pays for every stored row's norm.
            mode = ("donot_use_mm_for_euclid_dist" if stop - start <= 25
                    else "use_mm_for_euclid_dist_if_necessary")
            dist = torch.cdist(everything[start:stop], everything, compute_mode=mode)
            keep = min(self.k + 1, total)
            best[start:stop, :keep] = dist.topk(keep, dim=1, largest=False).values
            if old:
                # The old rows whose nearest a new state displaces, and only those.
                to_old = dist[:, :old].T  # [old, c]
                closer = (to_old < best[:old, self.k:]).any(dim=1).nonzero().squeeze(1)
                if closer.numel():
                    merged = torch.cat([best[closer], to_old[closer]], dim=1)
                    best[closer] = merged.topk(self.k + 1, dim=1, largest=False).values
        self._len = total

    def kth(self, index: torch.Tensor) -> torch.Tensor:
        """The bonus distance of stored rows ``index`` ``[B]``: the ``(k+1)``-th smallest
        distance, or the farthest when fewer than ``k + 1`` states are stored."""
        if self._len == 0:
            raise RuntimeError("StoredNeighbours holds no states yet: extend it first.")
        return self._best[index, min(self.k, self._len - 1)]
