"""Meta-World preference results: PEBBLE vs SDP + PEBBLE on the paper's five tasks.

    python benchmarks/metaworld.py --tasks hammer drawer-open --seeds 0 1 2 3 4 --jobs 2
    python benchmarks/metaworld.py --scale paper --tasks window-open      # GPU machine
    python benchmarks/metaworld.py --tasks drawer-open --steps 100000 --seeds 0 1 2 --jobs 2
    python benchmarks/metaworld.py --tasks door-lock --seeds 0 --extra total_steps=2000  # smoke

Each run is ``recipes/pebble.py`` in its own process (one torch thread) with the task's
preset (``feedback_preset``: the paper's budget, frequency, queries per session and
disagreement sampling). A finished run writes
``results/metaworld/<schedule>/<task>/<arm>_seed<k>.json`` (its curves of success and true
return, final success rate, AUC and the exact command) at once; ``<schedule>`` is the scale,
or ``cpu_100k`` for ``--steps 100000``. Re-running skips finished runs, so the benchmark
resumes, on another machine too once their files are committed. The report
``results/metaworld/<schedule>/<task>.md`` gives mean ± 95% CI of the final success rate (%)
and the AUC with Welch's one-sided test (SDP + PEBBLE > PEBBLE), as
``tab:preference_learning_metaworld_final_performance``, and the same for the true return.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sdp_torchrl.analysis import results_report
from sdp_torchrl.recipes import run_recipe_process, slug

# This file shares its name with the metaworld package, and its folder is the first on the
# import path when it runs: `import metaworld` here would find this file. Nothing here needs
# the package: every run is a recipe in its own process, started from the repository root.
ROOT = Path(__file__).resolve().parents[1]

TASKS = ["hammer", "door-unlock", "door-lock", "drawer-open", "window-open"]
# The paper's final success rates of the two arms (mean, 95% CI), for the report.
PAPER = {
    "hammer": {"pebble": (10.0, 13.58), "sdp+pebble": (66.0, 21.18)},
    "door-unlock": {"pebble": (42.0, 34.35), "sdp+pebble": (80.0, 15.68)},
    "door-lock": {"pebble": (38.0, 30.06), "sdp+pebble": (80.0, 7.84)},
    "drawer-open": {"pebble": (4.0, 7.01), "sdp+pebble": (36.0, 25.16)},
    "window-open": {"pebble": (34.0, 37.44), "sdp+pebble": (54.0, 26.35)},
}
ARMS = {"pebble": False, "sdp+pebble": True}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=TASKS, choices=[*TASKS, "door-open"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--scale", default="cpu", choices=["cpu", "paper"])
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (one core each)")
    parser.add_argument("--steps", type=int, default=None,
                        help="env steps per run instead of the preset's (a reduced schedule; "
                             "its results go to <scale>_<steps/1000>k/)")
    parser.add_argument("--extra", nargs="*", default=[], help="more Hydra overrides")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "metaworld")
    args = parser.parse_args()
    schedule = args.scale if args.steps is None else f"{args.scale}_{args.steps // 1000}k"
    steps = [] if args.steps is None else [f"total_steps={args.steps}"]
    runs_root = ROOT / "runs" / "benchmarks" / "metaworld" / schedule
    jobs = []
    # Seed-major: both arms of a seed finish close together, so a stopped benchmark leaves
    # paired seeds.
    for task in args.tasks:
        for seed in args.seeds:
            for arm, sdp in ARMS.items():
                overrides = [f"env_id=metaworld:{task}", f"sdp={str(sdp).lower()}",
                             f"scale={args.scale}", f"seed={seed}", "plot=false", *steps,
                             *args.extra]
                run_dir = runs_root / slug(task) / arm / f"seed{seed}"
                result = args.out / schedule / task / f"{arm}_seed{seed}.json"
                jobs.append((task, arm, overrides, run_dir, result))
    with ThreadPoolExecutor(args.jobs) as pool:
        done = list(pool.map(lambda j: (j[0], j[1], run_recipe_process(
            ROOT / "recipes" / "pebble.py", *j[2:], root=ROOT)), jobs))
    for task in args.tasks:
        by_arm = {arm: [r for t, a, r in done if t == task and a == arm] for arm in ARMS}
        title = f"Meta-World {task}, {args.scale} preset" + (
            f", {args.steps:,} env steps (reduced)" if args.steps else "")
        print(results_report(title, by_arm, args.out / schedule / f"{task}.md", PAPER.get(task),
                     "success rate (%)"))


if __name__ == "__main__":
    main()
