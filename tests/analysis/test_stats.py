import math

import pytest

from sdp_torchrl.analysis import auc, ci95, final_score, welch_from_ci_rows, welch_test


def test_auc_is_the_sum_of_evaluations():
    assert auc([1.0, 2.0, 3.5]) == 6.5
    assert final_score([1.0, 2.0, 3.5]) == 3.5


def test_ci95_uses_population_std():
    values = [1.0, 2.0, 3.0, 4.0]
    std0 = math.sqrt(sum((v - 2.5) ** 2 for v in values) / 4)  # 1.118...
    assert ci95(values) == pytest.approx(1.96 * std0 / 2)


def test_welch_is_one_sided_by_default():
    a, b = [5.0, 6.0, 7.0, 8.0], [1.0, 3.0, 2.0, 4.0]
    one = welch_test(a, b)
    two = welch_test(a, b, alternative="two-sided")
    assert one == pytest.approx(two / 2)
    assert welch_test(b, a) > 0.5


@pytest.mark.parametrize(("sdp", "base", "paper_p"), [
    # tab:preference_learning_dmcontrol_final_performance, n = 5 seeds
    ((533.94, 57.71), (226.4, 136.35), 0.007),    # cartpole, PEBBLE
    ((490.07, 50.07), (173.9, 100.26), 0.001),    # walker, PEBBLE
    ((704.63, 102.27), (582.51, 67.62), 0.062),   # cheetah, PEBBLE
    ((616.78, 279.34), (681.59, 68.05), 0.645),   # cheetah, RUNE
    ((767.78, 140.67), (550.51, 211.19), 0.089),  # quadruped, SURF
    ((682.34, 65.08), (642.52, 84.3), 0.266),     # cheetah, SURF
])
def test_regenerates_the_papers_p_values(sdp, base, paper_p):
    p = welch_from_ci_rows(*sdp, *base, n=5)
    assert round(p, 3) == paper_p


def test_two_sided_does_not_match_the_paper():
    p = welch_from_ci_rows(533.94, 57.71, 226.4, 136.35, n=5, alternative="two-sided")
    assert round(p, 3) == 0.013


def test_ci_rows_round_trip_through_raw_values():
    values = [500.0, 520.0, 610.0, 450.0, 588.0]
    other = [200.0, 90.0, 300.0, 250.0, 190.0]
    from statistics import mean

    p_raw = welch_test(values, other)
    p_rows = welch_from_ci_rows(mean(values), ci95(values), mean(other), ci95(other), n=5)
    assert p_raw == pytest.approx(p_rows, rel=1e-9)
