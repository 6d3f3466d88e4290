"""Reference curve of the SAC oracle: ``recipes/sac.py`` with the ``cpu`` preset.

Runs one process per seed (``--jobs`` at a time, one torch thread each, the measured best
use of 2 cores), then writes ``results/sac_oracle_<task>.{md,json,png}`` with the curves,
wall times and the exact command. Re-running skips finished seeds and resumes crashed ones
(the recipe resumes from its checkpoint).

    python benchmarks/sac_oracle.py --env-id dmc:cartpole-swingup --seeds 0 1 2 --jobs 3
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np

from sdp_torchrl.recipes import slug
from sdp_torchrl.training import read_metrics

ROOT = Path(__file__).resolve().parents[1]


def run_dir(out: Path, env_id: str, seed: int) -> Path:
    return out / slug(env_id) / f"seed{seed}"


def launch(args: argparse.Namespace) -> None:
    pending = []
    for seed in args.seeds:
        rd = run_dir(args.out, args.env_id, seed)
        if (rd / "summary.json").exists():
            print(f"seed {seed}: finished, skipped")
            continue
        cmd = [sys.executable, str(ROOT / "recipes" / "sac.py"), f"env_id={args.env_id}",
               f"seed={seed}", "scale=cpu", f"total_steps={args.steps}", "threads=1",
               f"run_dir={rd}", "wandb.mode=disabled", *args.overrides]
        pending.append((seed, cmd, rd))
    running: list[tuple[int, subprocess.Popen]] = []
    while pending or running:
        while pending and len(running) < args.jobs:
            seed, cmd, rd = pending.pop(0)
            rd.mkdir(parents=True, exist_ok=True)
            log = open(rd / "stdout.log", "a")
            print(f"seed {seed}: {shlex.join(cmd)}  (log: {rd / 'stdout.log'})", flush=True)
            running.append((seed, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)))
        seed, proc = running[0]
        if proc.wait() != 0:
            print(f"seed {seed}: failed with exit code {proc.returncode}", flush=True)
        running.pop(0)


def report(args: argparse.Namespace, command: str) -> None:
    curves, walls = {}, {}
    for seed in args.seeds:
        rd = run_dir(args.out, args.env_id, seed)
        if not (rd / "metrics.csv").exists():
            continue
        metrics = read_metrics(rd)
        if "eval/score" in metrics:
            curves[seed] = metrics["eval/score"]
        summary = rd / "summary.json"
        if summary.exists():
            walls[seed] = json.loads(summary.read_text())["wall_time_s"]
    if not curves:
        print("no results yet")
        return
    name = slug(args.env_id.split(":", 1)[1])
    out_base = ROOT / "results" / f"sac_oracle_{name}"
    data = {"command": command, "env_id": args.env_id, "preset": "cpu",
            "curves": {s: {"steps": c[0].tolist(), "score": c[1].tolist()} for s, c in curves.items()},
            "wall_time_s": walls}
    out_base.with_suffix(".json").write_text(json.dumps(data, indent=2))
    finals = [c[1][-1] for c in curves.values()]
    best = [c[1].max() for c in curves.values()]
    lines = [f"# SAC oracle, `cpu` preset, `{args.env_id}`", "",
             "Command (rerun it to reproduce; finished seeds are skipped):", "",
             f"    {command}", "",
             "| seed | final eval return | best eval return | first step with return >= 750 | wall time (min) |",
             "|---|---|---|---|---|"]
    for seed, (steps, score) in curves.items():
        hit = steps[score >= 750]
        lines.append(f"| {seed} | {score[-1]:.1f} | {score.max():.1f} | "
                     f"{hit[0] if len(hit) else 'never'} | "
                     f"{walls[seed] / 60:.1f} |" if seed in walls else
                     f"| {seed} | {score[-1]:.1f} | {score.max():.1f} | "
                     f"{hit[0] if len(hit) else 'never'} | running |")
    lines += ["", f"Mean final return {np.mean(finals):.1f} (min {np.min(finals):.1f}) over "
              f"{len(finals)} seeds; mean best {np.mean(best):.1f}.", "",
              "Each evaluation is the mean true return of 10 deterministic episodes. Seeds ran "
              "as parallel processes with one torch thread each on a 2-core machine, so wall "
              "times include that sharing.", "", "## Curves", "",
              "| step | " + " | ".join(f"seed {s}" for s in curves) + " |",
              "|---|" + "---|" * len(curves)]
    all_steps = sorted(set().union(*[set(c[0].tolist()) for c in curves.values()]))
    for step in all_steps:
        row = []
        for steps, score in curves.values():
            idx = np.nonzero(steps == step)[0]
            row.append(f"{score[idx[0]]:.1f}" if len(idx) else "")
        lines.append(f"| {step} | " + " | ".join(row) + " |")
    out_base.with_suffix(".md").write_text("\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for seed, (steps, score) in curves.items():
        ax.plot(steps, score, label=f"seed {seed}")
    ax.axhline(750, color="gray", ls="--", lw=1, label="750")
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval return (true reward)")
    ax.set_title(f"SAC oracle, cpu preset, {args.env_id}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_base.with_suffix(".png"), dpi=120)
    print(f"wrote {out_base}.md/.json/.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--jobs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "benchmarks" / "sac_oracle")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for the recipe")
    args = parser.parse_args()
    command = "python benchmarks/sac_oracle.py " + shlex.join(
        [a for a in sys.argv[1:] if a != "--report-only"])
    if not args.report_only:
        launch(args)
    report(args, command)


if __name__ == "__main__":
    main()
