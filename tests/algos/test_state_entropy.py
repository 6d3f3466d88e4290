"""PEBBLE's state-entropy bonus against a brute-force k-NN and a direct running std."""

import numpy as np
import pytest
import torch

from sdp_torchrl.algos import StateEntropyBonus, StoredNeighbours
from sdp_torchrl.algos._state_entropy import RunningMeanStd


def brute_force_kth(states, stored, k):
    """Every distance, sorted: the (k+1)-th smallest (the state itself is the first)."""
    dist = ((states[:, None, :] - stored[None, :, :]) ** 2).sum(-1).sqrt()
    return dist.sort(dim=1).values[:, k]


@pytest.mark.parametrize("chunk_size", [7, 64, 10_000])  # uneven chunks, one chunk
def test_knn_distance_matches_brute_force(chunk_size):
    gen = torch.Generator().manual_seed(0)
    stored = torch.randn(150, 4, generator=gen, dtype=torch.float64)
    states = torch.cat([stored[:10], torch.randn(6, 4, generator=gen, dtype=torch.float64)])
    bonus = StateEntropyBonus(k=5, chunk_size=chunk_size)
    assert torch.allclose(bonus.knn_distance(states, stored), brute_force_kth(states, stored, 5))


def test_a_stored_state_skips_itself_as_its_own_neighbour():
    stored = torch.tensor([[0.0], [1.0], [3.0], [7.0]])
    # k = 1 on stored state 0: distances 0 (itself), 1, 3, 7 -> the (k+1)-th is 1.
    assert StateEntropyBonus(k=1).knn_distance(stored[:1], stored).item() == 1.0
    # Fewer stored states than k + 1: the farthest one.
    assert StateEntropyBonus(k=5).knn_distance(stored[:1], stored).item() == 7.0


def test_running_std_equals_the_std_of_everything_seen():
    gen = np.random.default_rng(0)
    batches = [gen.normal(3.0, 2.0, size=n) for n in (5, 17, 1, 40)]
    stats = RunningMeanStd(eps=0.0 + 1e-12)
    for b in batches:
        stats.update(torch.as_tensor(b))
    everything = np.concatenate(batches)
    assert stats.mean == pytest.approx(everything.mean(), rel=1e-9)
    assert stats.std == pytest.approx(everything.std(), rel=1e-6)


def test_the_bonus_is_the_distance_over_the_running_std():
    stored = torch.randn(50, 3, generator=torch.Generator().manual_seed(1))
    bonus = StateEntropyBonus(k=3)
    reward = bonus(stored[:8], stored)
    distance = brute_force_kth(stored[:8], stored, 3)
    assert reward.shape == (8, 1)
    assert torch.allclose(reward.squeeze(-1), distance / bonus.stats.std, atol=1e-6)


@pytest.mark.parametrize("block_pairs", [50, 1 << 22])  # many small blocks, one block
def test_stored_neighbours_match_a_search_of_everything_stored_so_far(block_pairs):
    gen = torch.Generator().manual_seed(2)
    neighbours = StoredNeighbours(k=5, block_pairs=block_pairs)
    stored = torch.empty(0, 3, dtype=torch.float64)
    for size in (150, 1, 0, 7, 40, 1):  # a prefill, then steps and blocks of steps
        new = torch.randn(size, 3, generator=gen, dtype=torch.float64)
        new[:1] *= 0.01  # states near others, so old rows' neighbours change
        neighbours.extend(new)
        stored = torch.cat([stored, new])
        index = torch.arange(len(stored))
        assert len(neighbours) == len(stored)
        assert torch.allclose(neighbours.kth(index), brute_force_kth(stored, stored, 5))


def test_stored_neighbours_with_fewer_states_than_k_give_the_farthest():
    neighbours = StoredNeighbours(k=5)
    neighbours.extend(torch.tensor([[0.0], [1.0]]))
    neighbours.extend(torch.tensor([[3.0], [7.0]]))
    assert neighbours.kth(torch.tensor([0, 3])).tolist() == [7.0, 7.0]
    with pytest.raises(RuntimeError, match="extend it first"):
        StoredNeighbours().kth(torch.tensor([0]))
