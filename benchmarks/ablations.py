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
in the first grid. The high-quality grid's policy is the actor of the cpu SAC oracle that
also teaches Deep TAMER (seed 0, committed under ``results/teachers/``), exported once.

Every grid runs the feedback-efficiency benchmark's cartpole schedule (``SCHEDULE``: 80k env
steps, feedback every 4000), so its SDP and baseline arms sit on the same axis as
``results/feedback_efficiency/``, and a run costs 13-17 min instead of the cpu preset's 25.

While a grid runs, and when it ends, this copies every finished run's ``config.yaml``,
``metrics.csv`` and ``summary.json`` to ``<out>/runs/<grid>/`` (committed, a few KB per run)
and writes ``experiments/report.py``'s table, curves and bar charts from that copy to
``<out>/``. ``<out>/README.md`` lists the exact commands.

Those snapshots also carry the benchmark across machines: before a grid starts, each one is
put back under ``runs/experiments/_snapshots/`` in the workdir, where the grids' ``reuse``
finds it. A run is taken from a snapshot only when its whole resolved config matches,
``code_version`` (the git commit) included, so run the benchmark from a checkout of the
commit the snapshots name (``git worktree add <dir> <commit>``) to resume it elsewhere.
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

import yaml

ROOT = Path(__file__).resolve().parents[1]

# Grid order: phases first, since it holds both shared arms (sdp, baseline).
GRIDS = ["ablation_phases", "ablation_zero_init", "ablation_fake_inputs", "ablation_no_relabel",
         "ablation_yu2022", "ablation_high_quality", "ablation_data_amount", "ablation_budget"]
SEEDS = [0, 1, 2]  # the study's seeds: what the README lists, and --seeds by default
TASK = {"ablation_budget": ["env_id=dmc:cartpole-swingup"]}  # the others: task=cartpole_scalar
ORACLE = ROOT / "results" / "teachers" / "sac_oracle_cartpole-swingup_seed0"  # committed
POLICY = Path("runs") / "experiments" / "cartpole_oracle_policy.pt"  # under --workdir
RESTORED = Path("runs") / "experiments" / "_snapshots"  # under --workdir, inside `reuse`
# A run's small files; summary.json last, since it marks the copy as a finished run.
_KEPT = ("config.yaml", "metrics.csv", "REUSED_FROM", "summary.json")
# The short schedule the committed grids ran, old SAC preset included: the same as
# benchmarks/feedback_efficiency.py's SCHEDULES["short"] (a test keeps them equal). Every
# arm is still on the swing-up plateau at its end; the grids' rerun at the schedule that
# learns is still to do.
SCHEDULE = ["total_steps=80000", "fb.schedule.feedback_frequency=4000", "sac.batch_size=128",
            "sac.frames_per_batch=1", "sac.target_update_freq=2", "sac.actor_scale=bounded_tanh",
            "eval_every=10000", "eval_episodes=5"]
SNAPSHOT_EVERY_S = 60


def grid_command(grid: str, seeds: list[int], policy: Path | None, extra: list[str]) -> list[str]:
    """The Hydra multirun command of one grid at cpu scale on cartpole-swingup."""
    task = TASK.get(grid, ["task=cartpole_scalar"])
    hq = [f"high_quality_policy={policy}"] if grid == "ablation_high_quality" else []
    return [sys.executable, str(ROOT / "recipes" / "pebble.py"), "--config-dir",
            str(ROOT / "experiments"), "--config-name", grid, "-m", "scale=cpu", *task,
            f"seed={','.join(map(str, seeds))}", *SCHEDULE, *hq, *extra]


def _rel(path: Path) -> str:
    return os.path.relpath(path, ROOT)


def high_quality_policy(workdir: Path) -> Path:
    """The cpu SAC oracle's actor as a policy checkpoint, exported once."""
    policy = workdir / POLICY
    if not policy.exists():
        if not (ORACLE / "summary.json").exists():
            sys.exit(f"The high-quality grid needs the committed cpu SAC oracle run in {ORACLE}, "
                     "which is missing: restore it with `git checkout -- results/teachers`, "
                     "or leave the grid out with --grids.")
        policy.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(ROOT / "experiments" / "export_policy.py"),
                        str(ORACLE), str(policy)], check=True, cwd=ROOT)
    return policy


def restore(grid: str, workdir: Path, out: Path) -> int:
    """Puts the grid's committed snapshots under ``<workdir>/runs/experiments/_snapshots``.

    There the grid's ``reuse`` copies a snapshot into a run whose resolved config matches
    it exactly (same code, same settings), instead of training that run again.
    """
    source, count = out / "runs" / grid, 0
    for summary in sorted(source.rglob("summary.json")):
        target = workdir / RESTORED / grid / summary.parent.relative_to(source)
        if not (target / "summary.json").exists():
            target.mkdir(parents=True, exist_ok=True)
            for name in _KEPT:
                if (summary.parent / name).exists():
                    shutil.copy2(summary.parent / name, target / name)
            count += 1
    return count


def snapshot(grid: str, workdir: Path, out: Path) -> None:
    """Copies the small files of the grid's finished runs to ``<out>/runs/<grid>``.

    A run copied from its own restored snapshot (``restore`` put ``<out>/runs/<grid>/<run>``
    at ``<workdir>/runs/experiments/_snapshots/<grid>/<run>``) is skipped: that snapshot is
    already there. A run copied from anywhere else, such as another grid's snapshot (a
    shared arm, reused on a fresh machine), is kept, so each grid's folder holds every arm
    its report compares.
    """
    source = workdir / "runs" / "experiments" / grid / "cpu"
    for summary in sorted(source.rglob("summary.json")):
        run = summary.parent.relative_to(source)
        origin = summary.parent / "REUSED_FROM"
        if origin.exists():
            # The recipes run in the workdir, so a relative origin is relative to it.
            origin = workdir / origin.read_text().strip()  # an absolute one stays as it is
            if origin.resolve() == (workdir / RESTORED / grid / run).resolve():
                continue
        target = out / "runs" / grid / run
        target.mkdir(parents=True, exist_ok=True)
        for name in _KEPT:
            if (summary.parent / name).exists():
                shutil.copy2(summary.parent / name, target / name)


def run_grid(command: list[str], grid: str, workdir: Path, out: Path, env: dict) -> int:
    """Runs one grid's multirun, snapshotting finished runs every minute; its exit code."""
    proc = subprocess.Popen(command, cwd=workdir, env=env)
    while True:
        try:
            return proc.wait(timeout=SNAPSHOT_EVERY_S)
        except subprocess.TimeoutExpired:
            snapshot(grid, workdir, out)  # a stopped machine loses no finished run


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grids", nargs="+", default=GRIDS, choices=GRIDS)
    parser.add_argument("--seeds", nargs="+", type=int, default=SEEDS)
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
    # PYTHONPATH: the recipes run the library next to this script (a worktree's own code).
    env = {**os.environ, "SDP_JOBS": str(args.jobs), "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "src")}
    for grid in args.grids:
        policy = None
        if grid == "ablation_high_quality":
            if not args.report_only:
                high_quality_policy(args.workdir)
            # Relative to the workdir, where the recipes run: a run's config names the file
            # by path, so an absolute one would keep another machine from matching its
            # snapshot.
            policy = POLICY
        command = grid_command(grid, args.seeds, policy, args.extra)
        if not args.report_only:
            restored = restore(grid, args.workdir, args.out)
            print(f"[ablations] {time.strftime('%H:%M:%S')} {grid}: {restored} snapshots "
                  f"restored; {shlex.join(command)}", flush=True)
            returncode = run_grid(command, grid, args.workdir, args.out, env)
            if returncode:
                print(f"[ablations] {grid} failed ({returncode}); its finished runs are "
                      "kept, re-run to resume. Going on with the next grid.", flush=True)
        snapshot(grid, args.workdir, args.out)
        # The snapshots, not the workdir, are what the report reads: on a fresh machine
        # --report-only has snapshots and no runs.
        finished = len(list((args.out / "runs" / grid).rglob("summary.json")))
        print(f"[ablations] {grid}: {finished} finished runs", flush=True)
        if finished:
            subprocess.run([sys.executable, str(ROOT / "experiments" / "report.py"), grid,
                            "--scale", "cpu", "--runs", _rel(args.out / "runs" / grid),
                            "--out", _rel(args.out)], cwd=ROOT, check=True)
    lines = ["# Ablations at cpu scale on `dmc:cartpole-swingup` (scalar ratings)", "",
             "Every number in this folder is from **cartpole-swingup with scalar ratings, "
             "SDP + R-PEBBLE against R-PEBBLE**, cpu presets (2x256 SAC, batch 128) on the "
             "feedback-efficiency schedule (80k env steps, feedback every 4000 steps, 20 "
             "ratings per session). The paper ran "
             "these ablations on walker-walk (scalar) and cheetah-run (preferences) at 0.5-1M "
             "steps; compare directions, not values.", "",
             "The budget grid uses the text's budgets (60, 100, 200); the other grids ask for "
             "the table's 1000, of which a cpu run has room for about 140 (a session of 20 "
             "every 4000 steps after the random and exploration steps).", "",
             "Grids (`SDP_JOBS=2`, one thread per run), in order:", ""]
    # The whole study, whichever grids and seeds this call ran: the README describes the folder.
    study = [grid_command(grid, SEEDS, POLICY if grid == "ablation_high_quality" else None, [])
             for grid in GRIDS]
    lines += [f"    {shlex.join(c).replace(sys.executable, 'python').replace(str(ROOT) + '/', '')}"
              for c in study]
    versions = sorted({str(yaml.safe_load(config.read_text()).get("code_version"))
                       for config in (args.out / "runs").rglob("config.yaml")})
    if versions:
        lines += ["", f"The snapshots were made by code {', '.join(f'`{v}`' for v in versions)}. "
                  "A run is taken from a snapshot only by the same code, so resume from a "
                  "checkout of that commit (`git worktree add <dir> <commit>`, then copy this "
                  "folder, `results/teachers/` (the high-quality grid's oracle, committed "
                  "later) and the newest `benchmarks/ablations.py` into it; `benchmarks/` "
                  "and `results/` are not part of the code version)."]
    lines += ["", "All of it, resumable: `python benchmarks/ablations.py "
              f"--seeds {' '.join(map(str, SEEDS))} --jobs 2`. Tables: "
              "`<grid>_cpu.md` / `.tex`; curves `<grid>_cpu_dmc_cartpole-swingup.png`; bars "
              "`<grid>_cpu_bars.png`, `<grid>_cpu_auc_bars.png`. `runs/` holds each finished "
              "run's config and metrics; a run with `REUSED_FROM` copied an identical run of "
              "an earlier grid."]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
