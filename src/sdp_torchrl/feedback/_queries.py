"""Query selection: which candidate segments (pairs) to show the teacher.

PEBBLE's samplers (Lee et al., 2021): draw ``num_queries × large_batch`` candidates from the
query pool, score them with the reward ensemble, keep the ``num_queries`` most uncertain.
"""

from __future__ import annotations

from typing import Literal

import torch
from tensordict import TensorDictBase
from torch import nn

from sdp_torchrl.utils import module_device

__all__ = [
    "PREFERENCE_SCHEMES",
    "SCALAR_SCHEMES",
    "candidate_pool_size",
    "preference_query_scores",
    "scalar_query_scores",
    "select_preference_queries",
    "select_scalar_queries",
]

PREFERENCE_SCHEMES = ("uniform", "disagreement", "entropy")
SCALAR_SCHEMES = ("uniform", "disagreement")


def candidate_pool_size(num_queries: int, multiplier: int = 10) -> int:
    """How many candidates to draw for ``num_queries`` queries.

    PEBBLE scores ``mb_size × large_batch`` candidates (``large_batch = 10``) and keeps the
    top ``mb_size``. Uniform sampling needs no extra candidates; callers may draw exactly
    ``num_queries`` then.

    Args:
        num_queries: queries to select (``mb_size``).
        multiplier: candidates per query (BPref's ``large_batch``).

    Returns:
        ``num_queries * multiplier``.

    Examples:
        >>> from sdp_torchrl.feedback import candidate_pool_size
        >>> candidate_pool_size(20)
        200
    """
    if num_queries < 0:
        raise ValueError(f"num_queries must be >= 0, got {num_queries}.")
    if multiplier < 1:
        raise ValueError(f"multiplier must be >= 1, got {multiplier}.")
    return int(num_queries) * int(multiplier)


def _check_scheme(scheme: str, allowed: tuple[str, ...], what: str) -> None:
    if scheme not in allowed:
        hint = (" (entropy needs a preference between two segments; it is not defined for "
                "scalar queries)" if scheme == "entropy" else "")
        raise ValueError(f"Unknown {what} query scheme {scheme!r}{hint}; choose one of "
                         f"{list(allowed)}.")


def _check_count(num_queries: int, num_candidates: int) -> None:
    if num_queries < 0:
        raise ValueError(f"num_queries must be >= 0, got {num_queries}.")
    if num_queries > num_candidates:
        raise ValueError(f"cannot select {num_queries} queries from {num_candidates} "
                         "candidates; draw a larger candidate pool (see candidate_pool_size).")


def _keys(reward_model: object) -> tuple:
    keys = list(getattr(reward_model, "in_keys", None) or ())
    return tuple(keys) if len(keys) == 2 else ("observation", "action")


def _inputs(segment: TensorDictBase, reward_model: object) -> tuple[torch.Tensor, torch.Tensor]:
    obs_key, act_key = _keys(reward_model)
    device = module_device(reward_model)
    obs, act = segment.get(obs_key), segment.get(act_key)
    if device is not None:
        obs, act = obs.to(device), act.to(device)
    return obs, act


def _segment_returns(segment: TensorDictBase, reward_model: object) -> torch.Tensor:
    """Per-member predicted returns ``[K, M]`` of a ``[K, T]`` segment batch."""
    return reward_model.member_rewards(*_inputs(segment, reward_model)).sum(-2)


def _check_candidates(candidates: TensorDictBase) -> int:
    if candidates.batch_dims != 1:
        raise ValueError(f"candidates must have batch [K], got {tuple(candidates.batch_size)}.")
    return candidates.batch_size[0]


@torch.no_grad()
def preference_query_scores(
    candidates: TensorDictBase,
    reward_model: object,
    scheme: Literal["disagreement", "entropy"],
) -> torch.Tensor:
    """Uncertainty of each candidate pair under the reward ensemble (higher = ask first).

    For member ``m``, ``p_m = P(σ¹ ≻ σ⁰) = sigmoid(Σ_t r̂_m(σ¹_t) - Σ_t r̂_m(σ⁰_t))``
    (the paper's equation 1). Both segments of all candidates go through one ensemble call.

    - ``"disagreement"``: ``std_m(p_m)`` (``unbiased=False``), PEBBLE's disagreement sampling.
    - ``"entropy"``: ``mean_m H(p_m)`` with ``H(p) = -p ln p - (1-p) ln(1-p)`` in nats, the
      mean over members of each member's binary entropy, as BPref's entropy sampling
      (``p_hat_entropy`` averaged over members). It is computed from the logits, so it is
      exact for saturated ``p``.

    Args:
        candidates: batch ``[K]`` with ``"segment_0"`` and ``"segment_1"`` (``[K, T]``)
            holding the reward model's ``in_keys`` (``"observation"``, ``"action"``).
        reward_model: has ``member_rewards(observation, action) -> [*batch, M]``.
        scheme: ``"disagreement"`` or ``"entropy"``.

    Returns:
        Scores ``[K]``.
    """
    _check_scheme(scheme, PREFERENCE_SCHEMES[1:], "preference")
    _check_candidates(candidates)
    seg0, seg1 = candidates.get("segment_0"), candidates.get("segment_1")
    obs0, act0 = _inputs(seg0, reward_model)
    obs1, act1 = _inputs(seg1, reward_model)
    if obs0.shape == obs1.shape and act0.shape == act1.shape:
        ret = reward_model.member_rewards(torch.stack([obs0, obs1]),
                                          torch.stack([act0, act1])).sum(-2)  # [2, K, M]
        ret0, ret1 = ret[0], ret[1]
    else:  # segments of different lengths: two calls
        ret0 = reward_model.member_rewards(obs0, act0).sum(-2)
        ret1 = reward_model.member_rewards(obs1, act1).sum(-2)
    logit = (ret1 - ret0).float()  # [K, M]
    if scheme == "disagreement":
        return torch.sigmoid(logit).std(-1, unbiased=False)
    # H(sigmoid(d)) = p·softplus(-d) + (1 - p)·softplus(d), stable for large |d|.
    p = torch.sigmoid(logit)
    entropy = p * nn.functional.softplus(-logit) + (1 - p) * nn.functional.softplus(logit)
    return entropy.mean(-1)


@torch.no_grad()
def scalar_query_scores(candidates: TensorDictBase, reward_model: object) -> torch.Tensor:
    """Disagreement of each candidate segment: ``std_m(Σ_t r̂_m(σ_t))`` (``unbiased=False``).

    Args:
        candidates: batch ``[K]`` with ``"segment"`` (``[K, T]``).
        reward_model: has ``member_rewards(observation, action) -> [*batch, M]``.

    Returns:
        Scores ``[K]``.
    """
    _check_candidates(candidates)
    return _segment_returns(candidates.get("segment"), reward_model).float().std(
        -1, unbiased=False)


def _uniform(num_candidates: int, num_queries: int,
             generator: torch.Generator | None) -> torch.Tensor:
    device = generator.device if generator is not None else torch.device("cpu")
    return torch.randperm(num_candidates, generator=generator, device=device)[:num_queries]


def _on_candidates(index: torch.Tensor, candidates: TensorDictBase) -> torch.Tensor:
    """``index`` on the candidates' device, so ``candidates[index]`` works; scores may come
    from a reward model on another device (a pool on the CPU, a model on a GPU)."""
    device = candidates.device
    if device is None:  # a TensorDict without a device: its leaves say where it is
        leaf = next(iter(candidates.values(True, True)), None)
        device = leaf.device if leaf is not None else None
    return index if device is None else index.to(device)


def _top(scores: torch.Tensor, num_queries: int) -> torch.Tensor:
    # Stable sort: ties go to the lower candidate index, so selection is deterministic.
    return torch.argsort(scores, descending=True, stable=True)[:num_queries]


def select_preference_queries(
    candidates: TensorDictBase,
    reward_model: object,
    num_queries: int,
    scheme: Literal["uniform", "disagreement", "entropy"],
    *,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Pick ``num_queries`` preference queries from a candidate pool.

    ``"uniform"`` is a random subset (the reward model is not called);
    ``"disagreement"`` and ``"entropy"`` keep the top ``num_queries`` by
    :func:`preference_query_scores`, highest first (ties: lower index first).

    Args:
        candidates: batch ``[K]`` with ``"segment_0"`` and ``"segment_1"`` (``[K, T]``).
        reward_model: has ``member_rewards(observation, action) -> [*batch, M]``, e.g.
            :class:`~sdp_torchrl.rewards.RewardEnsemble`.
        num_queries: how many to select, at most ``K``.
        scheme: ``"uniform"``, ``"disagreement"`` or ``"entropy"``.
        generator: randomness of ``"uniform"``; the global generator when ``None``.

    Returns:
        int64 indices into ``candidates``, shape ``[num_queries]``, distinct, on the
        candidates' device (that of their leaves if ``candidates.device`` is None).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.feedback import select_preference_queries
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> model = RewardEnsemble(obs_dim=3, action_dim=1, hidden_sizes=(8,))
        >>> seg = lambda: TensorDict(observation=torch.randn(10, 5, 3),
        ...                          action=torch.randn(10, 5, 1), batch_size=[10, 5])
        >>> pool = TensorDict(segment_0=seg(), segment_1=seg(), batch_size=[10])
        >>> select_preference_queries(pool, model, 2, "disagreement").shape
        torch.Size([2])
    """
    _check_scheme(scheme, PREFERENCE_SCHEMES, "preference")
    num_candidates = _check_candidates(candidates)
    _check_count(num_queries, num_candidates)
    if scheme == "uniform":
        index = _uniform(num_candidates, num_queries, generator)
    else:
        index = _top(preference_query_scores(candidates, reward_model, scheme), num_queries)
    return _on_candidates(index, candidates)


def select_scalar_queries(
    candidates: TensorDictBase,
    reward_model: object,
    num_queries: int,
    scheme: Literal["uniform", "disagreement"],
    *,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Pick ``num_queries`` scalar (rating) queries from a candidate pool.

    ``"uniform"``: a random subset. ``"disagreement"``: the top ``num_queries`` by
    :func:`scalar_query_scores`, the std across members of the segment's predicted return.
    ``"entropy"`` needs a pairwise preference and raises ``ValueError``.

    Args:
        candidates: batch ``[K]`` with ``"segment"`` (``[K, T]``).
        reward_model: has ``member_rewards(observation, action) -> [*batch, M]``.
        num_queries: how many to select, at most ``K``.
        scheme: ``"uniform"`` or ``"disagreement"``.
        generator: randomness of ``"uniform"``; the global generator when ``None``.

    Returns:
        int64 indices into ``candidates``, shape ``[num_queries]``, distinct, on the
        candidates' device.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from sdp_torchrl.feedback import select_scalar_queries
        >>> seg = TensorDict(observation=torch.randn(6, 5, 3), action=torch.randn(6, 5, 1),
        ...                  batch_size=[6, 5])
        >>> pool = TensorDict(segment=seg, batch_size=[6])
        >>> select_scalar_queries(pool, None, 3, "uniform",
        ...                       generator=torch.Generator().manual_seed(0)).shape
        torch.Size([3])
    """
    _check_scheme(scheme, SCALAR_SCHEMES, "scalar")
    num_candidates = _check_candidates(candidates)
    _check_count(num_queries, num_candidates)
    if scheme == "uniform":
        index = _uniform(num_candidates, num_queries, generator)
    else:
        index = _top(scalar_query_scores(candidates, reward_model), num_queries)
    return _on_candidates(index, candidates)
