"""Scripted teachers against B-Pref's definitions, on hand-made reward segments."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import (
    TEACHER_PRESETS,
    ScriptedPreferenceTeacher,
    ScriptedScalarTeacher,
    Teacher,
    make_teacher,
)


def _segment(rewards: torch.Tensor) -> TensorDict:
    """A [B, T] segment with the given per-step true rewards [B, T]."""
    b, t = rewards.shape
    return TensorDict(
        observation=torch.zeros(b, t, 2),
        action=torch.zeros(b, t, 1),
        reward=rewards.float().unsqueeze(-1),
        index=torch.arange(b * t).reshape(b, t),
        batch_size=[b, t],
    )


def _pairs(r0: torch.Tensor, r1: torch.Tensor) -> TensorDict:
    return TensorDict(segment_0=_segment(r0), segment_1=_segment(r1), batch_size=[r0.shape[0]])


def _constant(returns: list[float], length: int = 4) -> torch.Tensor:
    """Per-step rewards whose sums over ``length`` steps are ``returns`` (exact in binary)."""
    return torch.tensor(returns).unsqueeze(-1).expand(-1, length) / length


def test_oracle_labels_and_ties():
    teacher = make_teacher("oracle")
    out = teacher.answer(_pairs(_constant([1.0, 3.0, 2.0]), _constant([2.0, 1.0, 2.0])))
    assert out.batch_size == torch.Size([3])
    assert out["label"].dtype == torch.float32
    # A tie goes to segment_0 (label 0), as BPref's 1*(R1 < R2).
    assert out["label"].tolist() == [1.0, 0.0, 0.0]
    assert out["mask"].dtype == torch.bool and out["mask"].all()


def test_reward_without_trailing_dim_is_accepted():
    r0, r1 = _constant([1.0, 3.0]), _constant([2.0, 1.0])
    q = TensorDict(segment_0=TensorDict(reward=r0.clone(), batch_size=r0.shape),
                   segment_1=TensorDict(reward=r1.clone(), batch_size=r1.shape),
                   batch_size=[2])
    assert make_teacher("oracle").answer(q)["label"].tolist() == [1.0, 0.0]


def test_thresholds_start_at_zero_so_equal_and_skip_are_inactive():
    teacher = ScriptedPreferenceTeacher(eps_equal=0.1, eps_skip=0.1, segment_length=10)
    assert teacher.thres_equal == 0.0 and teacher.thres_skip == 0.0
    out = teacher.answer(_pairs(_constant([0.1, 2.0]), _constant([0.1, 2.05])))
    assert out["label"].tolist() == [0.0, 1.0]
    assert out["mask"].all()


def test_equal_threshold_gives_half_after_observe_returns():
    teacher = make_teacher("equal", segment_length=10)
    # margin = 100 * 10 / 100 = 10, thres_equal = 0.1 * 10 = 1.
    teacher.observe_returns(mean_return=100.0, episode_length=100)
    assert teacher.thres_equal == pytest.approx(1.0)
    out = teacher.answer(_pairs(_constant([5.0, 5.0, 5.0, 7.0]),
                                _constant([5.5, 7.0, 6.0, 6.25])))
    # |diff| = 0.5 -> equal; 2 -> decisive; exactly 1 -> not equal (strict '<'); 0.75 -> equal.
    assert out["label"].tolist() == [0.5, 1.0, 1.0, 0.5]
    assert out["mask"].all()


def test_equal_pairs_get_half_even_after_mistakes():
    teacher = ScriptedPreferenceTeacher(eps_equal=0.1, eps_mistake=1.0, segment_length=10)
    teacher.observe_returns(100.0, 100)
    out = teacher.answer(_pairs(_constant([5.0, 5.0]), _constant([5.5, 9.0])))
    # eps_mistake = 1 flips every decisive label; the equal pair stays 0.5.
    assert out["label"].tolist() == [0.5, 0.0]


def test_skip_masks_low_return_pairs():
    teacher = make_teacher("skip", segment_length=10)
    teacher.observe_returns(mean_return=100.0, episode_length=100)
    assert teacher.thres_skip == pytest.approx(1.0)
    out = teacher.answer(_pairs(_constant([0.5, 0.5, 0.2, -3.0]),
                                _constant([0.8, 1.0, 3.0, 1.5])))
    # kept iff max(R0, R1) > 1 (strict).
    assert out["mask"].tolist() == [False, False, True, True]
    assert out["label"][2:].tolist() == [1.0, 1.0]


def test_skip_inactive_for_non_positive_threshold():
    teacher = make_teacher("skip", segment_length=10)
    teacher.observe_returns(mean_return=-50.0, episode_length=100)
    assert teacher.thres_skip < 0
    out = teacher.answer(_pairs(_constant([-9.0]), _constant([-8.0])))
    assert out["mask"].all()


def test_myopic_weighting_changes_the_label():
    t = 10
    r0 = torch.zeros(1, t)
    r0[0, 0] = 10.0   # all reward early: weight 0.9^9, discounted ≈ 3.87
    r1 = torch.zeros(1, t)
    r1[0, -1] = 9.0   # all reward on the last step: weight 1
    queries = _pairs(r0, r1)
    assert make_teacher("oracle").answer(queries)["label"].tolist() == [0.0]
    assert make_teacher("myopic").answer(queries)["label"].tolist() == [1.0]


def test_myopic_weights_are_gamma_power_steps_to_go():
    # Labels flip exactly when γ^(H-1-t) weighting reverses the order: step 0 of r0 vs
    # step 1 of r1 in a length-3 segment, weights γ² and γ.
    gamma = 0.5
    r0 = torch.tensor([[4.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    r1 = torch.tensor([[0.0, 1.9, 0.0], [0.0, 2.1, 0.0]])  # discounted 0.95, 1.05 vs 1.0
    out = ScriptedPreferenceTeacher(gamma=gamma).answer(_pairs(r0, r1))
    assert out["label"].tolist() == [0.0, 1.0]


def test_equal_mask_uses_undiscounted_sums():
    # Equal undiscounted sums, very different discounted ones: still 0.5.
    r0 = torch.tensor([[3.0, 0.0, 0.0]])
    r1 = torch.tensor([[0.0, 0.0, 3.0]])
    teacher = ScriptedPreferenceTeacher(gamma=0.5, eps_equal=0.1, segment_length=10)
    teacher.observe_returns(100.0, 100)
    assert teacher.answer(_pairs(r0, r1))["label"].tolist() == [0.5]


def test_mistake_flips_about_ten_percent():
    n = 10_000
    queries = _pairs(_constant([0.0] * n, 2), _constant([1.0] * n, 2))
    label = make_teacher("mistake", seed=0).answer(queries)["label"]
    flipped = (label == 0.0).float().mean().item()
    assert abs(flipped - 0.1) < 0.015
    assert set(label.unique().tolist()) <= {0.0, 1.0}


def test_noisy_matches_bradley_terry_frequency():
    n = 10_000
    # Half the pairs R1 - R0 = 1, half R1 - R0 = -2.
    r0 = _constant([0.0] * n + [2.0] * n, 2)
    r1 = _constant([1.0] * n + [0.0] * n, 2)
    label = make_teacher("noisy", seed=1).answer(_pairs(r0, r1))["label"]
    assert abs(label[:n].mean().item() - 1 / (1 + math.exp(-1.0))) < 0.015
    assert abs(label[n:].mean().item() - 1 / (1 + math.exp(2.0))) < 0.015


def test_beta_scales_the_logit():
    n = 10_000
    r0, r1 = _constant([0.0] * n, 2), _constant([0.5] * n, 2)
    label = ScriptedPreferenceTeacher(beta=4.0, seed=2).answer(_pairs(r0, r1))["label"]
    assert abs(label.mean().item() - 1 / (1 + math.exp(-2.0))) < 0.015


def test_randomness_is_reproducible_from_seed():
    queries = _pairs(_constant([0.0] * 200, 2), _constant([0.3] * 200, 2))
    a = make_teacher("noisy", seed=5).answer(queries)["label"]
    b = make_teacher("noisy", seed=5).answer(queries)["label"]
    c = make_teacher("noisy", seed=6).answer(queries)["label"]
    assert torch.equal(a, b)
    assert not torch.equal(a, c)


def test_squared_eps_quirk_squares_from_the_second_update():
    correct = ScriptedPreferenceTeacher(eps_equal=0.1, eps_skip=0.1, segment_length=10)
    quirk = ScriptedPreferenceTeacher(eps_equal=0.1, eps_skip=0.1, segment_length=10,
                                      squared_eps_quirk=True)
    for teacher in (correct, quirk):
        teacher.observe_returns(100.0, 100)
    assert quirk.thres_equal == pytest.approx(correct.thres_equal) == pytest.approx(1.0)
    for teacher in (correct, quirk):
        teacher.observe_returns(100.0, 100)
    assert correct.thres_equal == pytest.approx(1.0)
    assert quirk.thres_equal == pytest.approx(0.1)
    assert quirk.thres_skip == pytest.approx(0.1)
    queries = _pairs(_constant([5.0, 0.2]), _constant([5.5, 0.5]))
    a, b = correct.answer(queries), quirk.answer(queries)
    assert a["label"].tolist()[0] == 0.5 and b["label"].tolist()[0] == 1.0
    assert a["mask"].tolist() == [True, False] and b["mask"].tolist() == [True, True]


def test_presets_match_their_definitions():
    assert set(TEACHER_PRESETS) == {"oracle", "mistake", "noisy", "skip", "myopic", "equal"}
    expected = {
        "oracle": {},
        "mistake": {"eps_mistake": 0.1},
        "noisy": {"beta": 1.0},
        "skip": {"eps_skip": 0.1},
        "myopic": {"gamma": 0.9},
        "equal": {"eps_equal": 0.1},
    }
    defaults = {"beta": math.inf, "gamma": 1.0, "eps_mistake": 0.0, "eps_skip": 0.0,
                "eps_equal": 0.0}
    for name, params in expected.items():
        teacher = ScriptedPreferenceTeacher.preset(name)
        assert teacher.name == name
        for attr, value in {**defaults, **params}.items():
            assert getattr(teacher, attr) == value, (name, attr)


def test_preset_overrides_and_unknown_preset():
    teacher = make_teacher("mistake", seed=3, segment_length=25, name="m")
    assert (teacher.seed, teacher.segment_length, teacher.name) == (3, 25, "m")
    with pytest.raises(ValueError, match="oracle"):
        make_teacher("clairvoyant")


@pytest.mark.parametrize("kwargs", [{"beta": 0.0}, {"beta": -1.0}, {"gamma": 0.0},
                                    {"gamma": 1.5}, {"eps_mistake": 1.5},
                                    {"eps_skip": -0.1}, {"segment_length": 0}])
def test_invalid_arguments(kwargs):
    with pytest.raises(ValueError):
        ScriptedPreferenceTeacher(**kwargs)


def test_missing_reward_raises():
    seg = TensorDict(observation=torch.zeros(2, 3, 1), batch_size=[2, 3])
    with pytest.raises(KeyError, match="reward"):
        make_teacher("oracle").answer(TensorDict(segment_0=seg, segment_1=seg.clone(),
                                                 batch_size=[2]))


def test_scalar_teacher_sums_true_rewards():
    teacher = ScriptedScalarTeacher()
    rewards = torch.tensor([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]])
    out = teacher.answer(TensorDict(segment=_segment(rewards), batch_size=[2]))
    assert out["rating"].dtype == torch.float32
    assert out["rating"].tolist() == [6.0, -0.5]
    assert out["mask"].tolist() == [True, True]
    teacher.observe_returns(10.0, 100)  # no-op
    assert teacher.kind == "scalar" and teacher.name == "scalar-oracle"


def test_teachers_satisfy_the_protocol():
    assert isinstance(make_teacher("oracle"), Teacher)
    assert isinstance(ScriptedScalarTeacher(), Teacher)
    assert make_teacher("oracle").kind == "preference"


def _pair_batch(n: int = 64) -> TensorDict:
    gen = torch.Generator().manual_seed(3)
    seg = lambda: TensorDict(reward=torch.rand(n, 5, 1, generator=gen), batch_size=[n, 5])  # noqa: E731
    return TensorDict(segment_0=seg(), segment_1=seg(), batch_size=[n])


def test_a_restored_teacher_answers_on_as_the_original_would():
    original = make_teacher("mistake", seed=0)
    original.observe_returns(40.0, 1000)
    original.answer(_pair_batch())  # moves the generator
    restored = make_teacher("mistake", seed=99)
    restored.load_state_dict(original.state_dict())
    assert restored.state_dict()["thres_skip"] == original.thres_skip
    queries = _pair_batch()
    assert torch.equal(restored.answer(queries)["label"], original.answer(queries)["label"])


def test_stateless_teachers_save_nothing():
    assert ScriptedScalarTeacher().state_dict() == {}
