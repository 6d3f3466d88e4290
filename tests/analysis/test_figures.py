"""The appendix figures: each writes a PNG whose numbers match a direct computation."""

from __future__ import annotations

import numpy as np
import torch

from sdp_torchrl.analysis import (
    plot_state_distributions,
    plot_true_reward_distribution,
    plot_weight_histograms,
)
from sdp_torchrl.rewards import RewardEnsemble

PNG = b"\x89PNG"


def test_state_distributions_draw_the_shifted_feature_with_shared_edges(tmp_path):
    gen = torch.Generator().manual_seed(0)
    before = torch.randn(400, 4, generator=gen)
    after = torch.randn(300, 4, generator=gen)
    after[:, 2] += 3.0  # the agent update moved feature 2
    before[:, 3] = after[:, 3] = 1.0  # a constant feature is never drawn
    out = plot_state_distributions(before, after, tmp_path / "s.png", num_features=2, bins=10)
    assert out.path.read_bytes()[:4] == PNG
    features = out.values["features"].tolist()
    assert features[0] == 2 and 3 not in features and len(features) == 2
    for i, f in enumerate(features):
        pooled = torch.cat([before[:, f], after[:, f]]).double().numpy()
        edges = np.histogram_bin_edges(pooled, bins=10)
        np.testing.assert_allclose(out.values["edges"][i], edges)
        np.testing.assert_array_equal(out.values["before_counts"][i],
                                      np.histogram(before[:, f].double().numpy(), edges)[0])
        np.testing.assert_array_equal(out.values["after_counts"][i],
                                      np.histogram(after[:, f].double().numpy(), edges)[0])
    # The first principal component carries the shift: the two clouds' means sit ~3 apart.
    gap = out.values["after_pca"][:, 0].mean() - out.values["before_pca"][:, 0].mean()
    assert abs(abs(gap) - 3.0) < 0.3


def test_true_reward_histogram_marks_r_min_and_counts_every_transition(tmp_path):
    rewards = torch.tensor([0.0, 0.0, 0.02, 0.05, 0.4, 0.9]).reshape(-1, 1)
    out = plot_true_reward_distribution(rewards, 0.0, tmp_path / "r.png", bins=5)
    assert out.path.read_bytes()[:4] == PNG
    counts, edges = np.histogram(rewards.numpy().ravel(), bins=5, range=(0.0, 0.9))
    np.testing.assert_array_equal(out.values["counts"], counts)
    np.testing.assert_allclose(out.values["edges"], edges)
    assert np.isclose(float(out.values["mean_abs_gap"]), np.abs(rewards.double().numpy()).mean())
    # r_min outside the data still lies on the axis: the edges are stretched to reach it.
    shifted = plot_true_reward_distribution(rewards + 1.0, 0.0, tmp_path / "r2.png", bins=5)
    assert shifted.values["edges"][0] == 0.0 and shifted.values["counts"].sum() == 6
    assert np.isclose(float(shifted.values["mean_abs_gap"]), float((rewards + 1).mean()))


def test_weight_histograms_pool_the_members_of_each_layer(tmp_path):
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1, num_members=3, hidden_sizes=(16, 8))
    out = plot_weight_histograms(model, tmp_path / "w.png", bins=7)
    assert out.path.read_bytes()[:4] == PNG
    layers = sorted(k.split("/")[0] for k in out.values if k.endswith("/counts"))
    assert layers == ["layers.0", "layers.1", "layers.2"]
    for i, layer in enumerate(model.layers):
        w = layer.weight.detach().double().numpy().ravel()
        assert w.size == 3 * layer.weight.shape[1] * layer.weight.shape[2]
        counts, edges = np.histogram(w, bins=7)
        np.testing.assert_array_equal(out.values[f"layers.{i}/counts"], counts)
        np.testing.assert_allclose(out.values[f"layers.{i}/edges"], edges)
        assert float(out.values[f"layers.{i}/fraction_zero"]) == 0.0
    zero = plot_weight_histograms(model.zero_init_(), tmp_path / "z.png", include_bias=True)
    assert all(float(v) == 1.0 for k, v in zero.values.items() if k.endswith("/fraction_zero"))
    assert zero.values["layers.0/counts"].sum() == 3 * (6 * 16 + 16)
