"""The experiment runner: a Hydra multirun grid on the joblib process pool, re-run skips
finished runs, and the report turns the run folders into the paper's table."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ..recipes.test_pebble_recipe import TINY

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = sorted(p.stem for p in (ROOT / "experiments").glob("*.yaml"))


def _grid(tmp_path: Path, *extra: str, jobs: int = 2) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "recipes" / "pebble.py"), "--config-dir",
           str(ROOT / "experiments"), "--config-name", "preference_dmcontrol", "-m",
           "method=pebble", "sdp=true,false", "env_id=dmc:cartpole-swingup", "seed=0",
           "scale=cpu", *TINY, f"run_dir={tmp_path}/runs/sdp_${{sdp}}", *extra]
    env = {**os.environ, "SDP_JOBS": str(jobs), "OMP_NUM_THREADS": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=900)


def test_grid_runs_in_parallel_skips_finished_and_reports(tmp_path):
    first = _grid(tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    for arm in ("sdp_True", "sdp_False"):
        assert (tmp_path / "runs" / arm / "summary.json").exists()
    # The config's own sweep folder (its ${hydra.job.config_name} resolves in the sweeper).
    assert (tmp_path / "runs" / "experiments" / "preference_dmcontrol" / "hydra" / "multirun.yaml").exists()
    again = _grid(tmp_path, jobs=1)  # nothing to train: no pool to start
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stdout.count("already finished") == 2
    sys.path.insert(0, str(ROOT / "experiments"))
    import report

    rows = report.main(["preference_dmcontrol", "--scale", "cpu", "--runs",
                        str(tmp_path / "runs"), "--out", str(tmp_path / "out")])
    assert len(rows) == 1 and rows[0].n_baseline == rows[0].n_treatment == 1
    assert (tmp_path / "out" / "preference_dmcontrol_cpu.md").exists()
    assert (tmp_path / "out" / "preference_dmcontrol_cpu_dmc_cartpole-swingup.png").exists()


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_experiment_config_composes(name):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "experiments"), version_base="1.3"):
        # The recipe's configs are searched too, as when the recipe runs with --config-dir.
        cfg = compose(config_name=name, overrides=[
            f"hydra.searchpath=[file://{ROOT / 'recipes' / 'configs'}]"],
            return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    # The sweeper reads its folder before any job's HydraConfig exists: no ${hydra:...} there.
    from hydra.core.hydra_config import HydraConfig

    HydraConfig.instance().cfg = None
    assert str(cfg.hydra.sweep.dir) == f"runs/experiments/{name}/hydra"
    assert cfg.threads == 1
    assert set(cfg.hydra.sweeper.params) <= {
        "method", "sdp", "env_id", "seed", "fb.queries.budget", "feedback", "variant", "task",
        "fb.schedule.random_steps", "pair"}
