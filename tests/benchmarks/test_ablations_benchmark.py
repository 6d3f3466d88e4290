"""Smoke run of benchmarks/ablations.py: two grids on a tiny schedule, the second reusing
the arms the first trained, each snapshotted and reported, then resumed on a "fresh machine"
from the snapshots alone."""

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ..recipes.test_pebble_recipe import TINY

ROOT = Path(__file__).resolve().parents[2]


def _benchmark(name):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_the_snapshots_are_not_ignored_by_git():
    # They are what a fresh machine resumes from: an ignored snapshot is never committed.
    snapshot = ROOT / "results" / "ablations_cpu" / "runs" / "grid" / "seed0" / "summary.json"
    ignored = subprocess.run(["git", "check-ignore", "-q", str(snapshot)], cwd=ROOT)
    assert ignored.returncode == 1, "results/ablations_cpu/runs/ is ignored: see .gitignore"


def test_ablations_run_the_feedback_efficiency_schedule():
    ablations, efficiency = _benchmark("ablations"), _benchmark("feedback_efficiency")
    assert ["scale=cpu", *ablations.SCHEDULE] == efficiency.SCHEDULES["short"]
    command = ablations.grid_command("ablation_phases", [0, 1], None, ["total_steps=10"])
    # The extra overrides come last, so a smoke run's short schedule wins.
    assert command.index("total_steps=80000") < command.index("total_steps=10")


@pytest.mark.timeout(600)
def test_ablation_grids_run_share_their_arms_and_report(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "benchmarks/ablations.py", "--grids", "ablation_zero_init",
           "ablation_no_relabel", "--seeds", "0", "--jobs", "2", "--workdir", str(tmp_path),
           "--out", str(out), "--extra", *TINY, "variant=sdp,baseline"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=590)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    trained = sorted((out / "runs" / "ablation_zero_init").rglob("summary.json"))
    copied = sorted((out / "runs" / "ablation_no_relabel").rglob("summary.json"))
    assert len(trained) == len(copied) == 2
    assert not any((p.parent / "REUSED_FROM").exists() for p in trained)
    assert all((p.parent / "REUSED_FROM").exists() for p in copied)
    for grid in ("ablation_zero_init", "ablation_no_relabel"):
        rows = [line for line in (out / f"{grid}_cpu.md").read_text().splitlines()
                if line.startswith("| dmc:cartpole-swingup")]
        assert len(rows) == 1, rows  # the SDP arm against its baseline, one row
        assert "R-PEBBLE [baseline]" in rows[0] and "SDP + R-PEBBLE [sdp]" in rows[0]
        assert (out / f"{grid}_cpu_dmc_cartpole-swingup.png").exists()
    readme = (out / "README.md").read_text()
    assert "cartpole-swingup" in readme and "task=cartpole_scalar" in readme
    assert str(ROOT) not in readme
    # It lists the whole study, not just the grids and the smoke schedule this call ran.
    listed = [line for line in readme.splitlines() if "--config-name" in line]
    assert [line.split("--config-name ")[1].split()[0] for line in listed] == _benchmark("ablations").GRIDS
    assert all("seed=0,1,2" in line and "total_steps=80000" in line for line in listed)

    # A fresh machine: the run folders are gone, only the committed snapshots remain. The
    # same command trains nothing; every run is taken from its restored snapshot.
    shutil.rmtree(tmp_path / "runs")
    before = {p: p.read_bytes() for p in sorted((out / "runs").rglob("*")) if p.is_file()}
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=590)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "2 snapshots restored" in proc.stdout
    rerun = sorted((tmp_path / "runs" / "experiments").glob("ablation_*/cpu/**/summary.json"))
    assert len(rerun) == 4
    assert all((p.parent / "REUSED_FROM").exists() for p in rerun)
    assert not list((tmp_path / "runs" / "experiments").rglob("checkpoint"))  # none trained
    after = {p: p.read_bytes() for p in sorted((out / "runs").rglob("*")) if p.is_file()}
    assert after.keys() == before.keys()
    assert all(after[p] == before[p] for p in before if p.name == "metrics.csv")

    # --report-only on a machine that has the snapshots and no runs still writes the reports.
    shutil.rmtree(tmp_path / "runs")
    for report in out.glob("ablation_*_cpu.md"):
        report.unlink()
    proc = subprocess.run([*cmd, "--report-only"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "ablation_zero_init_cpu.md").exists() and (out / "ablation_no_relabel_cpu.md").exists()


def _finished_run(folder, reused_from=None):
    folder.mkdir(parents=True)
    for name in ("config.yaml", "metrics.csv", "summary.json"):
        (folder / name).write_text(name)
    if reused_from:
        (folder / "REUSED_FROM").write_text(reused_from)


def test_snapshot_keeps_arms_shared_from_another_grid_and_skips_the_grids_own(tmp_path):
    # A fresh machine: the phases grid's snapshots were restored, and the zero-init grid
    # reused its SDP arm from them, and its zero-init arm from its own restored snapshot.
    ablations = _benchmark("ablations")
    workdir, out = tmp_path / "work", tmp_path / "out"
    grid = workdir / "runs" / "experiments" / "ablation_zero_init" / "cpu"
    restored = "runs/experiments/_snapshots"
    _finished_run(grid / "sdp" / "seed0", f"{restored}/ablation_phases/sdp/seed0")
    # Its own snapshot, named relative to the workdir and absolutely: both skipped.
    _finished_run(grid / "zero_init" / "seed0", f"{restored}/ablation_zero_init/zero_init/seed0")
    _finished_run(grid / "zero_init" / "seed2",
                  str(workdir / restored / "ablation_zero_init" / "zero_init" / "seed2"))
    _finished_run(grid / "zero_init" / "seed1")  # trained here
    # Copied from its own grid's snapshot of another run: kept, it is not this run's.
    _finished_run(grid / "zero_init" / "seed3", f"{restored}/ablation_zero_init/zero_init/seed1")
    ablations.snapshot("ablation_zero_init", workdir, out)
    kept = sorted(str(p.parent.relative_to(out / "runs" / "ablation_zero_init"))
                  for p in (out / "runs").rglob("summary.json"))
    assert kept == ["sdp/seed0", "zero_init/seed1", "zero_init/seed3"]
    assert (out / "runs" / "ablation_zero_init" / "sdp" / "seed0" / "REUSED_FROM").exists()
