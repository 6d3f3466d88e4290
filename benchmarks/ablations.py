"""The paper's ablations at cpu scale on cartpole-swingup (scalar ratings, SDP + R-PEBBLE).

    python benchmarks/ablations.py --seeds 0 1 2 --jobs 2          # every grid, resumable
    python benchmarks/ablations.py --grids ablation_phases --seeds 0
    python benchmarks/ablations.py --report-only                   # tables and plots again

The paper ran its ablations on walker-walk (scalar) and cheetah-run (preferences). On two
CPU cores those take 11-20 h per grid even at ``scale=cpu``, so this runs every grid of
``experiments/ablation_*.yaml`` on ``dmc:cartpole-swingup`` with scalar ratings instead
(``task=cartpole_scalar``; ``env_id=`` for the budget grid, which has no task group).
Every number this writes is a cartpole number; the report says so.

Each grid is one Hydra multirun of ``recipes/pebble.py`` on the joblib pool (``SDP_JOBS``
processes, one torch thread each), so a re-run skips finished runs and resumes crashed ones
from their checkpoints, and the SDP and baseline arms the grids share train once
(``reuse``). Grids run one after another in the order below, which trains those shared arms
in the first grid. The high-quality grid's policy is the cpu SAC oracle's actor
(``benchmarks/sac_oracle.py``, seed 0), exported once.

For each grid this copies every finished run's ``config.yaml``, ``metrics.csv`` and
``summary.json`` to ``<out>/runs/<grid>/`` (committed, a few KB per run) and writes
``experiments/report.py``'s table, curves and bar charts from that copy to ``<out>/``.
``<out>/README.md`` lists the exact commands.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Grid order: phases first, since it holds both shared arms (sdp, baseline).
GRIDS = ["ablation_phases", "ablation_zero_init", "ablation_fake_inputs", "ablation_no_relabel",
         "ablation_yu2022", "ablation_high_quality", "ablation_data_amount", "ablation_budget"]
TASK = {"ablation_budget": ["env_id=dmc:cartpole-swingup"]}  # the others: task=cartpole_scalar
ORACLE = ROOT / "runs" / "benchmarks" / "sac_oracle" / "dmc_cartpole-swingup" / "seed0"
POLICY = Path("runs") / "experiments" / "cartpole_oracle_policy.pt"  # under --workdir
_KEPT = ("config.yaml", "metrics.csv", "summary.json", "REUSED_FROM")


def grid_command(grid: str, seeds: list[int], policy: Path | None, extra: list[str]) -> list[str]:
    """The Hydra multirun command of one grid at cpu scale on cartpole-swingup."""
    task = TASK.get(grid, ["task=cartpole_scalar"])
    hq = [f"high_quality_policy={policy}"] if grid == "ablation_high_quality" else []
    return [sys.executable, str(ROOT / "recipes" / "pebble.py"), "--config-dir",
            str(ROOT / "experiments"), "--config-name", grid, "-m", "scale=cpu", *task,
            f"seed={','.join(map(str, seeds))}", *hq, *extra]


def _rel(path: Path) -> str:
    return os.path.relpath(path, ROOT)


def high_quality_policy(workdir: Path) -> Path:
    """The cpu SAC oracle's actor as a policy checkpoint, exported once."""
    policy = workdir / POLICY
    if not policy.exists():
        if not (ORACLE / "summary.json").exists():
            sys.exit(f"The high-quality grid needs a finished cpu SAC oracle run in {ORACLE}: "
                     "run `python benchmarks/sac_oracle.py --seeds 0` first, or leave the "
                     "grid out with --grids.")
        policy.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(ROOT / "experiments" / "export_policy.py"),
                        str(ORACLE), str(policy)], check=True, cwd=ROOT)
    return policy


def snapshot(grid: str, workdir: Path, out: Path) -> int:
    """Copies the small files of the grid's finished runs to ``<out>/runs/<grid>``."""
    source = workdir / "runs" / "experiments" / grid / "cpu"
    count = 0
    for summary in sorted(source.rglob("summary.json")):
        target = out / "runs" / grid / summary.parent.relative_to(source)
        target.mkdir(parents=True, exist_ok=True)
        for name in _KEPT:
            if (summary.parent / name).exists():
                shutil.copy2(summary.parent / name, target / name)
        count += 1
    return count


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grids", nargs="+", default=GRIDS, choices=GRIDS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel (SDP_JOBS)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "ablations_cpu")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite the snapshots and reports from the finished runs")
    parser.add_argument("--extra", nargs="*", default=[],
                        help="more Hydra overrides for every grid (a smoke run's short schedule)")
    parser.add_argument("--workdir", type=Path, default=ROOT,
                        help="where the grids run: their runs/experiments folder lies here")
    args = parser.parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "SDP_JOBS": str(args.jobs), "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    commands = []
    for grid in args.grids:
        policy = None
        if grid == "ablation_high_quality":
            policy = (args.workdir / POLICY if args.report_only
                      else high_quality_policy(args.workdir))  # a report needs only its name
        command = grid_command(grid, args.seeds, policy, args.extra)
        commands.append(command)
        if not args.report_only:
            print(f"[ablations] {time.strftime('%H:%M:%S')} {grid}: {shlex.join(command)}",
                  flush=True)
            proc = subprocess.run(command, cwd=args.workdir, env=env)
            if proc.returncode:
                print(f"[ablations] {grid} failed ({proc.returncode}); its finished runs are "
                      "kept, re-run to resume. Going on with the next grid.", flush=True)
        finished = snapshot(grid, args.workdir, args.out)
        print(f"[ablations] {grid}: {finished} finished runs", flush=True)
        if finished:
            subprocess.run([sys.executable, str(ROOT / "experiments" / "report.py"), grid,
                            "--scale", "cpu", "--runs", _rel(args.out / "runs" / grid),
                            "--out", _rel(args.out)], cwd=ROOT, check=True)
    lines = ["# Ablations at cpu scale on `dmc:cartpole-swingup` (scalar ratings)", "",
             "Every number in this folder is from **cartpole-swingup with scalar ratings, "
             "SDP + R-PEBBLE against R-PEBBLE**, cpu presets (2x256 SAC, batch 128, 100k "
             "env steps, feedback every 5000 steps, 20 ratings per session). The paper ran "
             "these ablations on walker-walk (scalar) and cheetah-run (preferences) at 0.5-1M "
             "steps; compare directions, not values.", "",
             "The budget grid uses the text's budgets (60, 100, 200); the other grids ask for "
             "the table's 1000, of which a cpu run has room for about 200 (a session of 20 "
             "every 5000 steps after the random and exploration steps).", "",
             "Grids (`SDP_JOBS=2`, one thread per run), in order:", ""]
    lines += [f"    {shlex.join(c).replace(sys.executable, 'python').replace(str(ROOT) + '/', '')}"
              for c in commands]
    lines += ["", "All of it, resumable: `python benchmarks/ablations.py "
              f"--seeds {' '.join(map(str, args.seeds))} --jobs {args.jobs}`. Tables: "
              "`<grid>_cpu.md` / `.tex`; curves `<grid>_cpu_dmc_cartpole-swingup.png`; bars "
              "`<grid>_cpu_bars.png`, `<grid>_cpu_auc_bars.png`. `runs/` holds each finished "
              "run's config and metrics; a run with `REUSED_FROM` copied an identical run of "
              "an earlier grid."]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
