"""experiments/report.py on hand-written run folders: the transfer grid's rows, runs joined
from other grids (Deep TAMER's column, the SAC oracle's curves) and the data-amount grid's
rows."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ..analysis.test_tables import _write_run, _write_transfer_run

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments"))
import report  # noqa: E402


def test_transfer_report_compares_prior_task_data_with_pebble_and_with_target_task_data(tmp_path):
    grid = tmp_path / "transfer_exp" / "cpu"
    for seed in range(2):
        for variant, sdp, final in (("baseline", False, 10.0), ("prior_task", True, 50.0),
                                    ("target_task", True, 60.0)):
            _write_transfer_run(grid / variant, f"seed{seed}", [0.0, final + seed], sdp=sdp,
                                variant=variant, seed=seed)
    rows = report.main(["transfer_exp", "--scale", "cpu", "--runs", str(grid),
                        "--out", str(tmp_path / "out")])
    pairs = [(r.baseline[2:], r.treatment[2:]) for r in rows]
    assert pairs == [((False, "baseline"), (True, "prior_task")),
                     ((False, "baseline"), (True, "target_task")),
                     ((True, "target_task"), (True, "prior_task"))]
    assert {r.env_id for r in rows} == {"dmc:walker-walk"}
    assert rows[2].final["baseline"][0] == pytest.approx(60.5)
    assert rows[2].final["treatment"][0] == pytest.approx(50.5)
    for suffix in (".md", "_bars.png", "_auc_bars.png", "_dmc_walker-walk.png"):
        assert (tmp_path / "out" / f"transfer_exp_cpu{suffix}").exists(), suffix


def test_join_adds_deep_tamer_rows_and_oracle_curves_on_the_grids_tasks_only(tmp_path):
    root = tmp_path / "experiments"
    for seed in range(2):
        for sdp, final in ((False, 300.0), (True, 900.0)):
            _write_run(root / "scalar_dmcontrol" / "cpu", f"pebble_{sdp}_{seed}",
                       [0.0, final + seed], feedback="scalar", sdp=sdp, seed=seed,
                       env_id="dmc:walker-walk")
        _write_run(root / "scalar_dmcontrol_deep_tamer" / "cpu", f"tamer{seed}",
                   [0.0, 30.0 + seed], method="deep_tamer", feedback="scalar", seed=seed,
                   env_id="dmc:walker-walk")
        for env_id in ("dmc:walker-walk", "dmc:cheetah-run"):
            _write_run(root / "sac_oracle_scalar" / "cpu", f"sac_{env_id[4:]}_{seed}",
                       [0.0, 950.0], oracle=True, seed=seed, env_id=env_id)
    argv = ["scalar_dmcontrol", "--scale", "cpu", "--runs", str(root / "scalar_dmcontrol" / "cpu"),
            "--out", str(tmp_path / "out")]
    alone = report.main(argv)
    assert [r.baseline[0] for r in alone] == ["pebble"]
    rows = report.main([*argv, "--join", "scalar_dmcontrol_deep_tamer", "sac_oracle_scalar"])
    # Deep TAMER against SDP + R-PEBBLE, as the tables; SAC only as a curve.
    assert [(r.baseline, r.treatment) for r in rows] == [
        (("deep_tamer", "scalar", False), ("pebble", "scalar", True)),
        (("pebble", "scalar", False), ("pebble", "scalar", True))]
    text = (tmp_path / "out" / "scalar_dmcontrol_cpu.md").read_text()
    # 4 R-PEBBLE runs, 2 Deep TAMER and 2 SAC on walker-walk; SAC's cheetah-run runs are
    # not on the grid's tasks.
    assert "and scalar_dmcontrol_deep_tamer, sac_oracle_scalar (8 finished)" in text
    assert not (tmp_path / "out" / "scalar_dmcontrol_cpu_dmc_cheetah-run.png").exists()


def test_data_amount_grid_compares_each_amount_with_the_smallest(tmp_path):
    # SDP arms only, as the paper's figure: 5k, 15k and 50k transitions, finals 10/20/30.
    grid = tmp_path / "ablation_data_amount" / "cpu"
    for seed in range(2):
        for amount, final in ((5000, 10.0), (15000, 20.0), (50000, 30.0)):
            _write_run(grid, f"data{amount}_seed{seed}", [0.0, final + seed], feedback="scalar",
                       sdp=True, seed=seed, variant=f"sdp_data{amount}")
    rows = report.main(["ablation_data_amount", "--scale", "cpu", "--runs", str(grid),
                        "--out", str(tmp_path / "out")])
    assert [(r.baseline[3], r.treatment[3]) for r in rows] == [
        ("sdp_data5000", "sdp_data15000"), ("sdp_data5000", "sdp_data50000")]
    assert rows[0].final["baseline"][0] == pytest.approx(10.5)
    assert rows[1].final["treatment"][0] == pytest.approx(30.5)
    assert (tmp_path / "out" / "ablation_data_amount_cpu_bars.png").exists()


def test_a_data_amount_grid_with_baselines_compares_at_equal_amounts_only(tmp_path):
    # The 15k baseline is missing (say it failed): its SDP arm gets no row rather than a
    # row of another kind (against 5k SDP) mixed into a table of baseline rows.
    grid = tmp_path / "grid" / "cpu"
    for variant, sdp in (("baseline_data5000", False), ("sdp_data5000", True),
                         ("sdp_data15000", True), ("sdp_data5k", True)):
        _write_run(grid, variant, [0.0, 1.0], feedback="scalar", sdp=sdp, variant=variant)
    rows = report.ablation_comparisons(report.load_runs(grid))
    assert [(r.baseline[3], r.treatment[3]) for r in rows] == [("baseline_data5000", "sdp_data5000")]


def test_smallest_amount_reads_only_numeric_data_amounts_of_the_same_arm():
    arms = {("pebble", "scalar", True, v) for v in ("sdp_data15000", "sdp_data5000", "sdp_data5k",
                                                    "zero_init")}
    arms.add(("pebble", "scalar", False, "sdp_data1000"))  # another SDP switch
    smallest = ("pebble", "scalar", True, "sdp_data5000")
    assert report._smallest_amount(arms, ("pebble", "scalar", True, "sdp_data15000")) == smallest
    assert report._smallest_amount(arms, ("pebble", "scalar", True, "sdp_data5k")) is None
    assert report._smallest_amount(arms, ("pebble", "scalar", True, "zero_init")) is None


def test_bars_read_the_numbers_in_arm_names_as_numbers():
    # A string sort puts budget100 and budget200 before budget60.
    arms = [("pebble", "scalar", sdp, f"budget{b}") for b in (200, 60, 100) for sdp in (True, False)]
    assert [a[3] for a in sorted(arms, key=report._bar_order)] == [
        "budget60", "budget60", "budget100", "budget100", "budget200", "budget200"]
    assert sorted(["sdp_data50000", "sdp_data5000", "sdp_data15000"], key=report._natural) == [
        "sdp_data5000", "sdp_data15000", "sdp_data50000"]


def test_budget_grid_rows_come_in_budget_order(tmp_path):
    grid = tmp_path / "ablation_budget" / "cpu"
    for budget in (200, 60, 100):
        for sdp in (False, True):
            _write_run(grid, f"b{budget}_{sdp}", [0.0, float(budget) + sdp], feedback="scalar",
                       sdp=sdp, variant=f"budget{budget}")
    rows = report.ablation_comparisons(report.load_runs(grid))
    assert [(r.baseline[2:], r.treatment[2:]) for r in rows] == [
        ((False, f"budget{b}"), (True, f"budget{b}")) for b in (60, 100, 200)]
