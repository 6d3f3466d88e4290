"""The paper's figures that are not learning curves (its appendix C).

- :func:`plot_state_distributions`: state features of policy rollouts before and after
  SDP's agent update phase (``fig:changing_state_distr``);
- :func:`plot_true_reward_distribution`: the true reward of random-policy transitions, with
  the pseudo-label ``r_min`` marked (``fig:true_reward_random_data``), a quick check of
  ``r_min`` for a new task;
- :func:`plot_weight_histograms`: the reward model's weights per layer after pre-training
  (``fig:SDP_model_weights``: pre-training does not drive them to zero).

Each returns a :class:`FigureData`: the PNG's path and the numbers drawn, so a figure can be
checked against a direct computation (and its numbers quoted without reading pixels).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from sdp_torchrl.analysis._plots import pyplot, save_figure


@dataclass(frozen=True)
class FigureData:
    """A written figure and the numbers it shows.

    Attributes:
        path: the PNG.
        values: named arrays, as documented by the function that drew the figure.
    """

    path: Path
    values: dict[str, np.ndarray] = field(default_factory=dict)


def _as_2d(x: torch.Tensor | np.ndarray, name: str) -> np.ndarray:
    arr = x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
    arr = arr.reshape(-1, arr.shape[-1]).astype(np.float64)
    if len(arr) == 0:
        raise ValueError(f"{name} holds no rows.")
    return arr


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return -(-n // cols), cols


def plot_state_distributions(
    before: torch.Tensor | np.ndarray,
    after: torch.Tensor | np.ndarray,
    path: str | Path,
    *,
    num_features: int = 6,
    bins: int = 30,
    labels: tuple[str, str] = ("after pre-training", "after agent update"),
    title: str = "",
) -> FigureData:
    """Histograms of state features from two sets of rollouts, and their 2-D PCA.

    The paper shows six state features of the policy after the reward pre-training phase
    (purple) and after the agent update phase (blue). The features drawn here are the
    ``num_features`` whose means differ most in units of the pooled standard deviation
    (constant features are skipped); both sets share each feature's bin edges. A last
    panel projects both sets on the first two principal components of the pooled states.

    Args:
        before: observations ``[..., D]`` of rollouts before the agent update phase.
        after: observations ``[..., D]`` of rollouts after it.
        path: the PNG to write.
        num_features: feature panels (at most D).
        bins: bins per histogram.
        labels: legend entries of ``before`` and ``after``.
        title: the figure's title.

    Returns:
        :class:`FigureData` with ``features`` (the feature indices drawn, ``[F]``),
        ``edges`` (``[F, bins + 1]``), ``before_counts`` and ``after_counts``
        (``[F, bins]``), ``before_pca`` and ``after_pca`` (``[N, 2]``).

    Raises:
        ValueError: if the two sets differ in width or no feature varies.

    Examples:
        >>> import tempfile, torch
        >>> out = plot_state_distributions(torch.randn(200, 4), torch.randn(200, 4) + 1,
        ...                                tempfile.mkdtemp() + "/states.png", num_features=2)
        >>> out.values["before_counts"].sum(axis=1).tolist()
        [200, 200]
    """
    a, b = _as_2d(before, "before"), _as_2d(after, "after")
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"before has {a.shape[1]} features, after {b.shape[1]}.")
    pooled = np.concatenate([a, b])
    std = pooled.std(0)
    gap = np.where(std > 0, np.abs(a.mean(0) - b.mean(0)) / np.where(std > 0, std, 1), -1.0)
    order = [int(i) for i in np.argsort(-gap, kind="stable") if std[i] > 0]
    if not order:
        raise ValueError("Every state feature is constant over both sets; nothing to draw.")
    features = np.array(order[:num_features], dtype=np.int64)
    edges = np.stack([np.histogram_bin_edges(pooled[:, f], bins=bins) for f in features])
    counts_a = np.stack([np.histogram(a[:, f], bins=e)[0] for f, e in zip(features, edges, strict=True)])
    counts_b = np.stack([np.histogram(b[:, f], bins=e)[0] for f, e in zip(features, edges, strict=True)])
    # PCA of the pooled states: both sets in one frame, so a shift shows as a displacement.
    centred = pooled - pooled.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    comps = vt[:2].T
    proj = centred @ comps
    pca_a, pca_b = proj[: len(a)], proj[len(a):]

    plt = pyplot()
    rows, cols = _grid(len(features) + 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    flat = axes.ravel()
    for ax, f, e, ca, cb in zip(flat, features, edges, counts_a, counts_b, strict=False):
        ax.stairs(ca, e, fill=True, alpha=0.5, color="tab:purple", label=labels[0])
        ax.stairs(cb, e, fill=True, alpha=0.5, color="tab:blue", label=labels[1])
        ax.set_title(f"state feature {f}")
        ax.set_ylabel("count")
    ax = flat[len(features)]
    ax.scatter(pca_a[:, 0], pca_a[:, 1], s=4, alpha=0.4, color="tab:purple", label=labels[0])
    ax.scatter(pca_b[:, 0], pca_b[:, 1], s=4, alpha=0.4, color="tab:blue", label=labels[1])
    ax.set_title("PCA of the states")
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2" if comps.shape[1] > 1 else "")
    ax.legend(fontsize="small")
    for extra in flat[len(features) + 1:]:
        extra.set_visible(False)
    if title:
        fig.suptitle(title)
    return FigureData(save_figure(fig, path), {
        "features": features, "edges": edges, "before_counts": counts_a,
        "after_counts": counts_b, "before_pca": pca_a, "after_pca": pca_b})


def plot_true_reward_distribution(
    rewards: torch.Tensor | np.ndarray,
    r_min: float,
    path: str | Path,
    *,
    bins: int = 50,
    title: str = "",
) -> FigureData:
    """Histogram of the true per-step reward of (random-policy) transitions, ``r_min`` marked.

    SDP pseudo-labels such transitions ``r_min``; the paper's figure shows that random
    data's true rewards sit close to it, so the labelling bias is small. For a new task,
    mass far from the line says ``r_min`` (or the data) is a poor choice.

    Args:
        rewards: true rewards, any shape (flattened).
        r_min: the task's pseudo-label.
        path: the PNG to write.
        bins: histogram bins (edges span the data and ``r_min``).
        title: the figure's title.

    Returns:
        :class:`FigureData` with ``counts`` (``[bins]``), ``edges`` (``[bins + 1]``),
        ``mean`` and ``mean_abs_gap`` (the mean of ``|r - r_min|``, the labelling bias).

    Examples:
        >>> import tempfile
        >>> out = plot_true_reward_distribution([0.0, 0.05, 0.0, 0.3], 0.0,
        ...                                     tempfile.mkdtemp() + "/r.png", bins=3)
        >>> out.values["counts"].tolist()
        [3, 0, 1]
    """
    r = (rewards.detach().cpu().numpy() if isinstance(rewards, torch.Tensor)
         else np.asarray(rewards)).reshape(-1).astype(np.float64)
    if len(r) == 0:
        raise ValueError("rewards holds no values.")
    lo, hi = min(r.min(), r_min), max(r.max(), r_min)
    counts, edges = np.histogram(r, bins=bins, range=(lo, hi) if hi > lo else None)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.5))
    ax.stairs(counts, edges, fill=True, alpha=0.7, color="tab:purple")
    ax.axvline(r_min, color="black", linestyle="--", label=f"r_min = {r_min:g} (pseudo-label)")
    ax.set_xlabel("true reward per step")
    ax.set_ylabel("transitions")
    ax.set_title(title or f"true reward of {len(r)} transitions")
    ax.legend()
    return FigureData(save_figure(fig, path), {
        "counts": counts, "edges": edges, "mean": np.array(r.mean()),
        "mean_abs_gap": np.array(np.abs(r - r_min).mean())})


def plot_weight_histograms(
    model: torch.nn.Module,
    path: str | Path,
    *,
    bins: int = 50,
    include_bias: bool = False,
    title: str = "",
) -> FigureData:
    """One histogram per layer of a model's parameters (every ensemble member pooled).

    The paper's figure shows the reward model's weights after SDP pre-training, to show
    that regressing on ``r_min`` does not drive them to zero (unlike the zero-weight
    ablation). Parameters are grouped by layer: the name without its last component
    (``layers.0.weight`` -> ``layers.0``).

    Args:
        model: e.g. a :class:`~sdp_torchrl.rewards.RewardEnsemble`.
        path: the PNG to write.
        bins: bins per histogram.
        include_bias: pool the biases with the weights of their layer.
        title: the figure's title.

    Returns:
        :class:`FigureData` with, per layer ``<name>``, ``<name>/counts``, ``<name>/edges``
        and ``<name>/fraction_zero`` (the share of exactly-zero entries).

    Examples:
        >>> import tempfile
        >>> from sdp_torchrl.rewards import RewardEnsemble
        >>> out = plot_weight_histograms(RewardEnsemble(3, 1, hidden_sizes=(8,)),
        ...                              tempfile.mkdtemp() + "/w.png")
        >>> sorted(k for k in out.values if k.endswith("/counts"))
        ['layers.0/counts', 'layers.1/counts']
    """
    layers: dict[str, list[np.ndarray]] = {}
    for name, param in model.named_parameters():
        layer, _, kind = name.rpartition(".")
        if kind == "bias" and not include_bias:
            continue
        layers.setdefault(layer or name, []).append(param.detach().cpu().numpy().reshape(-1))
    if not layers:
        raise ValueError("The model has no parameters to draw.")
    plt = pyplot()
    rows, cols = _grid(len(layers))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    values: dict[str, np.ndarray] = {}
    for ax, (layer, parts) in zip(axes.ravel(), layers.items(), strict=False):
        w = np.concatenate(parts).astype(np.float64)
        counts, edges = np.histogram(w, bins=bins)
        values[f"{layer}/counts"], values[f"{layer}/edges"] = counts, edges
        values[f"{layer}/fraction_zero"] = np.array((w == 0).mean())
        ax.stairs(counts, edges, fill=True, alpha=0.7, color="tab:purple")
        ax.set_title(f"{layer} ({w.size} values)")
        ax.set_xlabel("value")
    for extra in axes.ravel()[len(layers):]:
        extra.set_visible(False)
    if title:
        fig.suptitle(title)
    return FigureData(save_figure(fig, path), values)

