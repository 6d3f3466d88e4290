import math

import pytest

from sdp_torchrl.analysis import (
    aligned_curves,
    auc,
    ci95,
    ci95_curve,
    final_score,
    paired_test,
    welch_from_ci_rows,
    welch_test,
)


def test_auc_is_the_sum_of_evaluations():
    assert auc([1.0, 2.0, 3.5]) == 6.5
    assert final_score([1.0, 2.0, 3.5]) == 3.5


def test_ci95_uses_population_std():
    values = [1.0, 2.0, 3.0, 4.0]
    std0 = math.sqrt(sum((v - 2.5) ** 2 for v in values) / 4)  # 1.118...
    assert ci95(values) == pytest.approx(1.96 * std0 / 2)


def test_ci95_curve_is_ci95_at_every_step():
    # Two runs (rows): at step 2 the values are 10 and 30, std(ddof=0) 10 -> 1.96 * 10 / sqrt(2).
    half = ci95_curve([[0.0, 10.0, 1.0], [0.0, 30.0, 4.0]])
    assert half == pytest.approx([0.0, 1.96 * 10 / math.sqrt(2), ci95([1.0, 4.0])])


def test_aligned_curves_cut_every_run_to_the_shortest():
    # Three runs, the last one evaluation short: the mean is over the two steps all reached.
    steps, curves = aligned_curves([[10, 20, 30], [10, 20, 30], [10, 20]],
                                   [[1.0, 2.0, 9.0], [3.0, 4.0, 9.0], [5.0, 9.0]])
    assert steps.tolist() == [10, 20]
    assert curves.tolist() == [[1.0, 2.0], [3.0, 4.0], [5.0, 9.0]]
    assert curves.mean(0).tolist() == [3.0, 5.0]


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


@pytest.mark.parametrize(("first", "second", "sizes", "paper_p"), [
    # tab:AUC_demographics (AUC) and tab:cs_vs_non_cs; first row < second row, Welch.
    # Sizes inferred (not printed): splits of cartpole's 12 / pendulum's 7 participants.
    ((8720.03, 3185.4), (11770.22, 1669.96), (6, 6), 0.085),     # cartpole, female/male
    ((8587.13, 2772.96), (10134.67, 4822.22), (3, 4), 0.331),    # pendulum, female/male
    ((10109.54, 2370.61), (10923.05, 1292.83), (10, 2), 0.313),  # cartpole, age
    ((8619.07, 3381.48), (10607.93, 5249.72), (4, 3), 0.318),    # pendulum, age
    ((11044.55, 1783.25), (6247.99, 5186.47), (10, 2), 0.794),   # cartpole, education
    ((10188.88, 3858.95), (7677.85, 3540.7), (5, 2), 0.742),     # pendulum, education
    ((7677.84, 3540.70), (10188.70, 3858.94), (2, 5), 0.258),    # pendulum, Non-CS/CS AUC
])
def test_regenerates_the_papers_demographic_p_values(first, second, sizes, paper_p):
    p = welch_from_ci_rows(*first, *second, n=sizes[0], n_b=sizes[1], alternative="less")
    assert round(p, 3) == paper_p
    # Neither the two-sided test nor the other direction gives the printed value.
    for other in ("two-sided", "greater"):
        assert round(welch_from_ci_rows(*first, *second, n=sizes[0], n_b=sizes[1],
                                        alternative=other), 3) != paper_p


def test_cartpole_cs_rows_come_near_but_not_to_the_digit():
    # tab:cs_vs_non_cs, cartpole, Non-CS (2) vs CS (10): printed 0.183 (AUC) and 0.692.
    auc_p = welch_from_ci_rows(8258.44, 1898.47, 10208.11, 2311.16, n=2, n_b=10,
                               alternative="less")
    final_p = welch_from_ci_rows(648.88, 35.17, 614.14, 114.81, n=2, n_b=10,
                                 alternative="less")
    assert round(auc_p, 3) == 0.184 and round(final_p, 3) == 0.693


def test_paired_test_is_a_t_test_on_the_differences():
    treatment, baseline = [5.0, 7.0, 6.0, 9.0], [4.0, 4.5, 5.5, 6.0]
    d = [t - b for t, b in zip(treatment, baseline, strict=True)]  # 1, 2.5, 0.5, 3
    mean = sum(d) / 4
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / 3)
    t = mean / (sd / 2)
    from scipy import stats

    assert paired_test(treatment, baseline) == pytest.approx(stats.t.sf(t, 3))
    assert paired_test(treatment, baseline, "two-sided") == pytest.approx(2 * stats.t.sf(t, 3))
    assert math.isnan(paired_test([1.0], [0.0]))
    with pytest.raises(ValueError, match="one baseline value per treatment value"):
        paired_test([1.0, 2.0], [1.0])


def test_learning_auc_sums_only_the_evaluations_after_the_learning_window_starts():
    from sdp_torchrl.analysis import learning_auc

    steps = [10_000, 50_000, 60_000, 70_000]
    scores = [16.0, 16.0, 150.0, 400.0]
    # 50k random steps: the evaluations at 10k and 50k are of the untrained actor.
    assert learning_auc(steps, scores, start=50_000) == 550.0
    assert learning_auc(steps, scores, start=0) == 582.0


def test_score_at_finds_the_evaluation_at_a_step_or_none():
    from sdp_torchrl.analysis import score_at

    assert score_at([10, 20, 30], [1.0, 5.0, 7.0], 20) == 5.0
    assert score_at([10, 20, 30], [1.0, 5.0, 7.0], 25) is None
