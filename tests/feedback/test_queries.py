"""Query selectors pick the candidates the ensemble is most uncertain about."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torch import nn

from sdp_torchrl.feedback import (
    candidate_pool_size,
    preference_query_scores,
    scalar_query_scores,
    select_preference_queries,
    select_scalar_queries,
)
from sdp_torchrl.rewards import RewardEnsemble

T = 2
# Per-member return gaps Σr̂(σ¹) - Σr̂(σ⁰) of five candidates, three members.
GAPS = torch.tensor([
    [0.0, 0.0, 0.0],      # agree on p = 0.5: std 0, entropy ln 2 (max)
    [-3.0, 0.0, 3.0],     # std ≈ 0.37, entropy ≈ 0.36
    [5.0, 5.0, 5.0],      # std 0, entropy ≈ 0.04
    [-1.0, 0.0, 1.0],     # std ≈ 0.19, entropy ≈ 0.62
    [10.0, -10.0, 10.0],  # std ≈ 0.47 (max), entropy ≈ 0
])


class _MemberIsFeature(nn.Module):
    """Fake ensemble: member m's reward is observation feature m (action ignored)."""

    def __init__(self) -> None:
        super().__init__()
        self.scale = nn.Parameter(torch.ones(()))
        self.calls = 0
        self.grad_enabled: list[bool] = []

    def member_rewards(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        self.grad_enabled.append(torch.is_grad_enabled())
        return observation * self.scale


def _segment(per_step: torch.Tensor) -> TensorDict:
    """[K, T] segment whose member returns are ``per_step * T`` ([K, M])."""
    k, m = per_step.shape
    return TensorDict(
        observation=per_step.unsqueeze(1).expand(k, T, m).clone(),
        action=torch.zeros(k, T, 1),
        reward=torch.zeros(k, T, 1),
        index=torch.arange(k * T).reshape(k, T),
        batch_size=[k, T],
    )


def _pairs(gaps: torch.Tensor = GAPS) -> TensorDict:
    gen = torch.Generator().manual_seed(0)
    base = torch.randn(gaps.shape[0], 1, generator=gen).expand_as(gaps)  # same for all members
    return TensorDict(segment_0=_segment(base / T), segment_1=_segment((base + gaps) / T),
                      batch_size=[gaps.shape[0]])


def test_disagreement_ranks_by_member_std_of_preference_probability():
    model = _MemberIsFeature()
    index = select_preference_queries(_pairs(), model, 3, "disagreement")
    assert index.dtype == torch.int64
    assert index.tolist() == [4, 1, 3]
    # One vectorised call over both segments of all candidates, without grad.
    assert model.calls == 1 and model.grad_enabled == [False]


def test_disagreement_scores_are_population_std():
    scores = preference_query_scores(_pairs(), _MemberIsFeature(), "disagreement")
    expected = torch.sigmoid(GAPS).std(-1, unbiased=False)
    torch.testing.assert_close(scores, expected, atol=1e-5, rtol=1e-5)


def test_entropy_ranks_by_mean_member_binary_entropy():
    model = _MemberIsFeature()
    index = select_preference_queries(_pairs(), model, 3, "entropy")
    assert index.tolist() == [0, 3, 1]
    assert model.calls == 1
    p = torch.sigmoid(GAPS)
    expected = (-(p * p.log()) - (1 - p) * (1 - p).log()).nan_to_num(0.0).mean(-1)
    scores = preference_query_scores(_pairs(), model, "entropy")
    torch.testing.assert_close(scores, expected, atol=1e-5, rtol=1e-5)
    assert scores[0].item() == pytest.approx(torch.log(torch.tensor(2.0)).item(), abs=1e-6)


def test_uniform_returns_distinct_valid_reproducible_indices():
    pool = _pairs(torch.zeros(50, 3))
    model = _MemberIsFeature()
    a = select_preference_queries(pool, model, 20, "uniform",
                                  generator=torch.Generator().manual_seed(0))
    b = select_preference_queries(pool, model, 20, "uniform",
                                  generator=torch.Generator().manual_seed(0))
    assert a.shape == (20,) and a.dtype == torch.int64
    assert len(set(a.tolist())) == 20
    assert a.min() >= 0 and a.max() < 50
    assert torch.equal(a, b)
    assert model.calls == 0  # uniform never queries the reward model


def test_segments_of_different_lengths():
    pool = _pairs()
    seg1 = pool["segment_1"]
    longer = TensorDict(observation=torch.cat([seg1["observation"]] * 2, 1) / 2,
                        action=torch.zeros(5, 2 * T, 1), batch_size=[5, 2 * T])
    pool = TensorDict(segment_0=pool["segment_0"], segment_1=longer, batch_size=[5])
    assert select_preference_queries(pool, _MemberIsFeature(), 3,
                                     "disagreement").tolist() == [4, 1, 3]


def test_works_with_the_reward_ensemble():
    model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,))
    pool = _pairs(torch.randn(12, 3))
    for scheme in ("disagreement", "entropy"):
        index = select_preference_queries(pool, model, 4, scheme)
        assert index.shape == (4,) and len(set(index.tolist())) == 4


def test_scalar_disagreement_ranks_by_std_of_segment_return():
    returns = torch.tensor([[1.0, 1.0, 1.0], [0.0, 5.0, -5.0], [2.0, 0.0, 1.0],
                            [10.0, 10.0, 10.0]])
    pool = TensorDict(segment=_segment(returns / T), batch_size=[4])
    model = _MemberIsFeature()
    assert select_scalar_queries(pool, model, 2, "disagreement").tolist() == [1, 2]
    torch.testing.assert_close(scalar_query_scores(pool, model),
                               returns.std(-1, unbiased=False))
    index = select_scalar_queries(pool, model, 4, "uniform",
                                  generator=torch.Generator().manual_seed(1))
    assert sorted(index.tolist()) == [0, 1, 2, 3]


def test_scalar_entropy_is_rejected():
    pool = TensorDict(segment=_segment(torch.zeros(4, 3)), batch_size=[4])
    with pytest.raises(ValueError, match="entropy"):
        select_scalar_queries(pool, _MemberIsFeature(), 2, "entropy")


def test_too_many_queries_and_unknown_scheme():
    with pytest.raises(ValueError, match="cannot select 6 queries from 5"):
        select_preference_queries(_pairs(), _MemberIsFeature(), 6, "disagreement")
    with pytest.raises(ValueError, match="cannot select"):
        select_scalar_queries(TensorDict(segment=_segment(torch.zeros(2, 3)), batch_size=[2]),
                              _MemberIsFeature(), 3, "uniform")
    with pytest.raises(ValueError, match="uniform"):
        select_preference_queries(_pairs(), _MemberIsFeature(), 2, "random")


def test_candidate_pool_size():
    assert candidate_pool_size(20) == 200
    assert candidate_pool_size(7, multiplier=3) == 21
    with pytest.raises(ValueError):
        candidate_pool_size(5, multiplier=0)
