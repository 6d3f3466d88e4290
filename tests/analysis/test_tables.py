"""Run folders back to the paper's table rows: values checked against hand computation."""

from __future__ import annotations

import math

import pytest
import yaml

from sdp_torchrl.analysis import (
    arm_bars,
    arm_stats,
    arm_title,
    bar_chart,
    compare,
    load_runs,
    plot_curves,
    read_run,
    to_latex,
    to_markdown,
    welch_test,
)


def _write_run(root, name, scores, *, method="pebble", feedback="preference", sdp=False,
               seed=0, env_id="dmc:cartpole-swingup", finished=True, oracle=False,
               variant=None, schedule=None):
    run = root / name
    run.mkdir(parents=True)
    cfg = {"env_id": env_id, "seed": seed}
    if not oracle:
        cfg.update(method=method, feedback=feedback, sdp=sdp)
    if schedule:
        cfg["resolved_feedback"] = {"schedule": schedule}
    if variant:
        cfg["variant_name"] = variant
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    rows = ["step,key,value,wall_time"]
    rows += [f"{10_000 * (i + 1)},eval/score,{s},0" for i, s in enumerate(scores)]
    (run / "metrics.csv").write_text("\n".join(rows) + "\n")
    if finished:
        (run / "summary.json").write_text("{}")
    return run


@pytest.fixture
def runs(tmp_path):
    # Finals: baseline 1, 2, 3 and SDP 4, 5, 6; AUCs add 10 to each.
    for seed, final in enumerate((1.0, 2.0, 3.0)):
        _write_run(tmp_path, f"base{seed}", [10.0, final], seed=seed)
        _write_run(tmp_path, f"sdp{seed}", [10.0, final + 3], seed=seed, sdp=True)
    _write_run(tmp_path, "unfinished", [0.0], finished=False)
    _write_run(tmp_path, "oracle", [900.0, 950.0], oracle=True)
    return load_runs(tmp_path)


def test_load_runs_reads_identity_and_skips_unfinished(tmp_path, runs):
    assert len(runs) == 7
    oracle = next(r for r in runs if r.run_dir.name == "oracle")
    assert oracle.arm == ("sac", "oracle", False)
    assert len(load_runs(tmp_path, finished_only=False)) == 8
    with pytest.raises(FileNotFoundError, match="config.yaml"):
        read_run(tmp_path / "nothing")


def test_compare_matches_hand_computation(runs):
    row = compare(runs, "dmc:cartpole-swingup", ("pebble", "preference", False),
                  ("pebble", "preference", True))
    half = 1.96 * math.sqrt(2 / 3) / math.sqrt(3)  # std(ddof=0) of (1, 2, 3) is sqrt(2/3)
    assert row.final["baseline"] == pytest.approx((2.0, half))
    assert row.final["treatment"] == pytest.approx((5.0, half))
    assert row.auc["treatment"] == pytest.approx((15.0, half))
    # Welch: t = 3 / sqrt(1/3 + 1/3) = 3.674 on 4 degrees of freedom.
    assert row.p_final["greater"] == pytest.approx(0.0106558, abs=1e-6)
    assert row.p_final["two-sided"] == pytest.approx(0.0213116, abs=1e-6)
    assert row.n_baseline == row.n_treatment == 3


def test_the_learning_auc_sums_the_evaluations_after_the_random_steps_and_exploration(tmp_path):
    # Evaluations at 10k, 20k, 30k; the window starts at 15k (10k random + 5k exploration),
    # so it sums the last two. Baseline 2+3 = 5 and 3+5 = 8; SDP 6+7 = 13 and 8+9 = 17.
    schedule = {"random_steps": 10_000, "unsup_steps": 5_000}
    for seed, (base, sdp) in enumerate((([1.0, 2.0, 3.0], [1.0, 6.0, 7.0]),
                                        ([1.0, 3.0, 5.0], [1.0, 8.0, 9.0]))):
        _write_run(tmp_path, f"base{seed}", base, seed=seed, schedule=schedule)
        _write_run(tmp_path, f"sdp{seed}", sdp, seed=seed, sdp=True, schedule=schedule)
    runs = load_runs(tmp_path)
    assert {r.learning_start for r in runs} == {15_000}
    row = compare(runs, "dmc:cartpole-swingup", ("pebble", "preference", False),
                  ("pebble", "preference", True))
    assert row.learning_auc["baseline"] == pytest.approx((6.5, 1.96 * 1.5 / math.sqrt(2)))
    assert row.learning_auc["treatment"] == pytest.approx((15.0, 1.96 * 2.0 / math.sqrt(2)))
    assert row.p_learning_auc["greater"] == pytest.approx(
        welch_test([13.0, 17.0], [5.0, 8.0]))
    assert "| 6 ± 2 | 15 ± 3 |" in to_markdown([row])


def test_missing_arm_is_a_clear_error(runs):
    with pytest.raises(ValueError, match="No finished RUNE run"):
        compare(runs, "dmc:cartpole-swingup", ("rune", "preference", False),
                ("rune", "preference", True))


def test_tables_and_figures(runs, tmp_path):
    row = compare(runs, "dmc:cartpole-swingup", ("pebble", "preference", False),
                  ("pebble", "preference", True))
    md = to_markdown([row], title="t")
    assert "| dmc:cartpole-swingup | PEBBLE | 2.0 ± 0.9 |" in md and "one-sided" in md
    assert "0.011" in md and "0.021" in md
    tex = to_latex([row], label="tab:x")
    assert r"$5.0 \pm 0.9$ & 0.011" in tex and r"\label{tab:x}" in tex
    assert plot_curves(runs, "dmc:cartpole-swingup", [row.baseline, row.treatment],
                       tmp_path / "c.png").stat().st_size > 0
    assert bar_chart([row], tmp_path / "b.png").stat().st_size > 0


def test_arm_titles():
    assert arm_title(("pebble", "scalar", True)) == "SDP + R-PEBBLE"
    assert arm_title(("deep_tamer", "scalar", False)) == "Deep TAMER"


def test_metaworld_rows_say_percent(tmp_path):
    for seed in range(2):
        _write_run(tmp_path, f"b{seed}", [10.0, 20.0 + seed], seed=seed, env_id="metaworld:hammer")
        _write_run(tmp_path, f"s{seed}", [10.0, 40.0 + seed], seed=seed, sdp=True,
                   env_id="metaworld:hammer")
    row = compare(load_runs(tmp_path), "metaworld:hammer", ("pebble", "preference", False),
                  ("pebble", "preference", True))
    assert "metaworld:hammer %" in to_markdown([row])
    assert r"hammer (\%)" in to_latex([row])


def test_ablation_variants_are_arms_of_their_own(tmp_path):
    import sys
    from pathlib import Path

    for seed in range(2):
        for variant, sdp, final in (("baseline", False, 1.0), ("sdp", True, 5.0),
                                    ("zero_init", True, 3.0)):
            run = _write_run(tmp_path, f"{variant}{seed}", [0.0, final + seed], sdp=sdp,
                             seed=seed, feedback="scalar")
            cfg = yaml.safe_load((run / "config.yaml").read_text())
            (run / "config.yaml").write_text(yaml.safe_dump({**cfg, "variant_name": variant}))
    runs = load_runs(tmp_path)
    assert {r.arm for r in runs} == {("pebble", "scalar", False, "baseline"),
                                     ("pebble", "scalar", True, "sdp"),
                                     ("pebble", "scalar", True, "zero_init")}
    assert arm_title(("pebble", "scalar", True, "zero_init")) == "SDP + R-PEBBLE [zero_init]"
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))
    import report

    rows = report.comparisons(runs)
    # Each arm against the baseline, then the ablated arm against the full SDP arm.
    assert [(r.baseline[3], r.treatment[3]) for r in rows] == [("baseline", "sdp"),
                                                               ("baseline", "zero_init"),
                                                               ("zero_init", "sdp")]
    assert rows[2].final["baseline"][0] == pytest.approx(3.5)  # zero_init's finals 3, 4
    assert rows[2].final["treatment"][0] == pytest.approx(5.5)
    assert rows[1].final["treatment"][0] == pytest.approx(3.5)


def _write_transfer_run(root, name, scores, *, sdp, variant, seed=0, finished=True):
    """A recipes/transfer.py folder: config at the top, the target's curve in target/, and
    the prior task's SAC run (a run folder of its own) in prior_sac/."""
    run = root / name
    (run / "target").mkdir(parents=True)
    cfg = {"pair": "walker", "seed": seed, "sdp": sdp, "variant_name": variant,
           "pairs": {"walker": {"prior_env_id": "dmc:walker-stand",
                                "target_env_id": "dmc:walker-walk"}}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    rows = ["step,key,value,wall_time"]
    rows += [f"{10_000 * (i + 1)},eval/score,{s},0" for i, s in enumerate(scores)]
    (run / "target" / "metrics.csv").write_text("\n".join(rows) + "\n")
    _write_run(run, "prior_sac", [190.0], env_id="dmc:walker-stand", oracle=True, seed=seed)
    if finished:
        (run / "summary.json").write_text("{}")
    return run


def test_transfer_runs_are_read_from_their_target_folder_without_their_prior_stage(tmp_path):
    _write_transfer_run(tmp_path, "sdp", [10.0, 40.0], sdp=True, variant="prior_task")
    _write_transfer_run(tmp_path, "pebble", [10.0, 20.0], sdp=False, variant="baseline")
    _write_transfer_run(tmp_path, "running", [5.0], sdp=True, variant="target_task",
                        finished=False)
    runs = load_runs(tmp_path)
    assert [(r.run_dir.name, r.env_id, r.arm) for r in runs] == [
        ("pebble", "dmc:walker-walk", ("pebble", "preference", False, "baseline")),
        ("sdp", "dmc:walker-walk", ("pebble", "preference", True, "prior_task"))]
    assert runs[1].scores.tolist() == [10.0, 40.0]
    # The unfinished run is read too, and its prior SAC run never is.
    assert {r.env_id for r in load_runs(tmp_path, finished_only=False)} == {"dmc:walker-walk"}
    assert read_run(tmp_path / "sdp" / "prior_sac").env_id == "dmc:walker-stand"


def test_arm_stats_by_hand_and_arm_bars(tmp_path):
    # Curves of unequal length are cut to the shortest (2 evaluations) for every arm.
    for seed, (a, b) in enumerate(((1.0, 3.0), (2.0, 7.0))):
        _write_run(tmp_path, f"base{seed}", [a, b, 100.0], seed=seed, variant="baseline")
        _write_run(tmp_path, f"sdp{seed}", [a + 1, b + 1], seed=seed, sdp=True, variant="sdp")
    runs = load_runs(tmp_path)
    base, sdp = ("pebble", "preference", False, "baseline"), ("pebble", "preference", True, "sdp")
    missing = ("pebble", "preference", True, "zero_init")
    finals = arm_stats(runs, "dmc:cartpole-swingup", [sdp, missing, base])
    # Finals 3 and 7: mean 5, std(ddof=0) 2, half-width 1.96·2/√2.
    assert [(s[0], s[3]) for s in finals] == [(sdp, 2), (base, 2)]
    assert finals[1][1:3] == pytest.approx((5.0, 1.96 * 2 / 2 ** 0.5))
    assert finals[0][1] == pytest.approx(6.0)
    aucs = arm_stats(runs, "dmc:cartpole-swingup", [base, sdp], what="auc")
    assert aucs[0][1:3] == pytest.approx((6.5, 1.96 * 2.5 / 2 ** 0.5))  # sums 4 and 9
    # Alone, the baseline keeps its third evaluation: the cut is to the arms asked for.
    assert arm_stats(runs, "dmc:cartpole-swingup", [base], what="auc")[0][1] == pytest.approx(106.5)
    with pytest.raises(ValueError, match="final"):
        arm_stats(runs, "dmc:cartpole-swingup", [base], what="mean")
    assert arm_bars(runs, [base, sdp], tmp_path / "bars.png").stat().st_size > 0
    with pytest.raises(ValueError, match="No finished run"):
        arm_bars(runs, [missing], tmp_path / "none.png")
