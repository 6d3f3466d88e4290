"""Which difference of the old cpu preset loses SDP's effect on cartpole-swingup.

    python experiments/diagnostics/effect_bisection.py --seeds 0 1 --jobs 2            # every step
    python experiments/diagnostics/effect_bisection.py --steps leaky_output per_step --seeds 0
    python experiments/diagnostics/effect_bisection.py --report-only
    python experiments/diagnostics/effect_bisection.py --dry-run                        # the commands

The cpu preset now runs the settings of the loop that showed SDP's effect at this scale
(issue "The paper's effect, shown"): batch 256, block collection, the target critics moved
after every update, TorchRL's biased-softplus std, a tanh reward output in every phase and
no exploration phase, with the preset's 200k learning steps after the 50k random steps
(100k until SDP's arm was seen to leave the plateau only after 130k). Each step here
is ``recipes/pebble.py`` with that preset and **one** difference of the old preset put back,
so a step whose SDP arm stays on the swing-up plateau (≈ 160) names a cause. ``full`` is
the new preset itself (the headline's SDP arm, ``experiments/studies/headline_preference.yaml``), and
``old_preset`` puts every difference back at once.

Each run is its own process (one torch thread). A finished run's curve goes to
``results/archive/effect_bisection/<step>_seed<k>.json`` at once; re-running skips finished runs.
The report, ``results/archive/effect_bisection_runs.md`` (``results/archive/effect_bisection.md`` reads
it), gives per step the final return, the AUC over
the learning window, the best evaluation and whether the run left the plateau (an
evaluation above ``PLATEAU``), with the command.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from sdp_torchrl.analysis import ci95, final_score, learning_auc
from sdp_torchrl.training import read_metrics

ROOT = Path(__file__).resolve().parents[2]

PLATEAU = 300.0  # the swing-up plateau ends near 200; balancing scores 500-850
BASE = ["env_id=dmc:cartpole-swingup", "method=pebble", "feedback=preference", "sdp=true",
        "fb.queries.budget=48", "scale=cpu", "eval_every=10000", "eval_episodes=5", "threads=1",
        "progress=false", "wandb.mode=disabled"]
# One difference of the old cpu preset each (before commit 941eb08).
STEPS: dict[str, list[str]] = {
    "full": [],
    "leaky_output": ["fb.reward_model.feedback_activation=leaky_relu"],
    "batch_128": ["sac.batch_size=128"],
    "per_step": ["sac.frames_per_batch=1"],
    "target_every_2": ["sac.target_update_freq=2"],
    "bounded_tanh_std": ["sac.actor_scale=bounded_tanh"],
    "exploration_2000": ["fb.schedule.unsup_steps=2000"],
    # Not a setting of the old preset: a difference the table of results/archive/effect_bisection.md
    # missed. TorchRL's SACLoss defaults to a Huber TD loss; the paper's (and ours) is MSE.
    "smooth_l1_critic": ["sac.critic_loss=smooth_l1"],
    "old_preset": ["fb.reward_model.feedback_activation=leaky_relu", "sac.batch_size=128",
                   "sac.frames_per_batch=1", "sac.target_update_freq=2",
                   "sac.actor_scale=bounded_tanh", "fb.schedule.unsup_steps=2000"],
}


def commands(steps: list[str], seeds: list[int], runs: Path, results: Path):
    """(result file, run folder, command) of every run not finished yet."""
    out = []
    for seed in seeds:
        for step in steps:
            result = results / f"{step}_seed{seed}.json"
            if result.exists():
                continue
            run_dir = runs / step / f"seed{seed}"
            cmd = [sys.executable, str(ROOT / "recipes" / "pebble.py"), *BASE, f"seed={seed}",
                   f"run_dir={run_dir}", *STEPS[step]]
            out.append((result, run_dir, cmd))
    return out


def _finish(result: Path, run_dir: Path) -> None:
    steps, scores = read_metrics(run_dir)["eval/score"]
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    schedule = config["resolved_feedback"]["schedule"]
    start = schedule["random_steps"] + schedule["unsup_steps"]
    # On the 10k grid only: a run whose length is no multiple of it adds a last evaluation.
    on_grid = [(t, s) for t, s in zip(steps.tolist(), scores.tolist(), strict=True)
               if t % 10_000 == 0]
    learning = [s for t, s in on_grid if t > start]
    result.write_text(json.dumps({
        "steps": steps.tolist(), "scores": scores.tolist(), "final": final_score(scores),
        "learning_auc": learning_auc([t for t, _ in on_grid], [s for _, s in on_grid], start),
        "best": float(max(learning, default=float("nan"))),
        "code_version": config.get("code_version"),
    }, indent=2))


def launch(pending, jobs: int) -> None:
    running = []
    while pending or running:
        while pending and len(running) < jobs:
            result, run_dir, cmd = pending.pop(0)
            run_dir.mkdir(parents=True, exist_ok=True)
            log = open(run_dir / "stdout.log", "a")
            print(f"start: {shlex.join(cmd)}", flush=True)
            running.append((result, run_dir, subprocess.Popen(cmd, stdout=log,
                                                              stderr=subprocess.STDOUT)))
        result, run_dir, proc = running.pop(0)
        if proc.wait() != 0:
            print(f"FAILED ({proc.returncode}): see {run_dir / 'stdout.log'}", flush=True)
            continue
        _finish(result, run_dir)
        print(f"done: {result.name}", flush=True)


def report(results: Path, out: Path) -> str:
    """The table of every step with finished seeds; writes ``out`` and returns its text."""
    lines = ["# SDP + PEBBLE on cartpole-swingup: the new cpu preset with one old setting back",
             "", "Written by `python experiments/diagnostics/effect_bisection.py` (its docstring says how). "
             "Every run: " + " ".join(f"`{o}`" for o in BASE) + ", i.e. 50k random steps then "
             "the preset's learning steps (200k on cartpole), 48 oracle preferences. Scores are true returns, 5 "
             "deterministic episodes per evaluation; mean ± 1.96·std(ddof=0)/√n. "
             f"\"left the plateau\": an evaluation above {PLATEAU:.0f} after the random steps.",
             "", "| step | overrides | n | final | learning-window AUC | best | left the plateau "
             "| finals by seed |", "|---|---|---|---|---|---|---|---|"]
    for step, overrides in STEPS.items():
        runs = [json.loads(p.read_text()) for p in sorted(results.glob(f"{step}_seed*.json"))]
        if not runs:
            continue
        finals = [r["final"] for r in runs]
        aucs = [r["learning_auc"] for r in runs]
        left = sum(r["best"] > PLATEAU for r in runs)
        by_seed = ", ".join(f"{f:.1f}" for f in finals)
        lines.append(f"| {step} | {' '.join(overrides) or '(the new preset)'} | {len(runs)} | "
                     f"{np.mean(finals):.1f} ± {ci95(finals):.1f} | {np.mean(aucs):.0f} ± "
                     f"{ci95(aucs):.0f} | {np.mean([r['best'] for r in runs]):.1f} | "
                     f"{left} of {len(runs)} | {by_seed} |")
    text = "\n".join(lines) + "\n"
    out.write_text(text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", nargs="+", choices=list(STEPS), default=list(STEPS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "benchmarks" / "effect_bisection")
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "archive" / "effect_bisection")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    args = parser.parse_args()
    args.results.mkdir(parents=True, exist_ok=True)
    pending = commands(args.steps, args.seeds, args.runs, args.results)
    if args.dry_run:
        for _, _, cmd in pending:
            print(shlex.join(cmd))
        return
    if not args.report_only:
        launch(pending, args.jobs)
    print(report(args.results, args.results.parent / "effect_bisection_runs.md"))


if __name__ == "__main__":
    main()
