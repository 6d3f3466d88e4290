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
        reward = self.knn_distance(next_states, stored)
        self.stats.update(reward)
        return (reward / max(self.stats.std, 1e-8)).unsqueeze(-1)
