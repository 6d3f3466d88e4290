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
import json
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# This file is named like the metaworld package: keep its folder off the import path so the
# library's `import metaworld` finds the real one.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

from sdp_torchrl.analysis import auc, ci95, ci95_curve, final_score, welch_test  # noqa: E402
from sdp_torchrl.recipes import slug  # noqa: E402
from sdp_torchrl.training import read_metrics  # noqa: E402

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


def run_arm(recipe: str, overrides: list[str], run_dir: Path, result: Path) -> dict:
    """Runs one recipe process unless ``result`` exists; writes and returns its result.

    Args:
        recipe: the recipe file under ``recipes/``.
        overrides: Hydra overrides of the run (``run_dir`` and the quiet flags are added).
        run_dir: the run's folder (the recipe resumes from it).
        result: the JSON file written when the run finishes.

    Returns:
        The result: the command, the ``eval/score`` curve, final score, AUC and summary.
    """
    if result.exists():
        return json.loads(result.read_text())
    command = [sys.executable, str(ROOT / "recipes" / recipe), *overrides, f"run_dir={run_dir}",
               "threads=1", "progress=false", "wandb.mode=disabled"]
    log = run_dir.with_suffix(".log")
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as out:
        proc = subprocess.run(command, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
    if proc.returncode:
        raise RuntimeError(f"{shlex.join(command)} failed ({proc.returncode}); see {log}")
    summary_dir = run_dir / "target" if (run_dir / "target").is_dir() else run_dir
    metrics = read_metrics(summary_dir)
    # As a reader reruns it from the repository root.
    rerun = shlex.join(command).replace(sys.executable, "python").replace(f"{ROOT}/", "")
    summary = json.loads((run_dir / "summary.json").read_text())
    if "run_dir" in summary:  # this machine's path, as the command names it
        summary["run_dir"] = summary["run_dir"].replace(f"{ROOT}/", "")
    out = {"command": rerun, **curves(metrics), "summary": summary}
    result.parent.mkdir(parents=True, exist_ok=True)
    result.write_text(json.dumps(out, indent=2))
    return out


def curves(metrics: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict:
    """A run's evaluation curve, final score and AUC (from ``read_metrics``), and, where the
    score is a success rate (Meta-World), the true return's too. A DMControl score *is* the
    return, so it gets no second curve."""
    steps, scores = metrics["eval/score"]
    out = {"steps": steps.tolist(), "scores": scores.tolist(),
           "final_score": final_score(scores), "auc": auc(scores)}
    if "eval/success_rate" in metrics:
        returns = metrics["eval/return"][1]
        out.update(returns=returns.tolist(), final_return=final_score(returns),
                   auc_return=auc(returns))
    return out


def report(title: str, results: dict[str, list[dict]], path: Path,
           paper: dict[str, tuple[float, float]] | None = None, metric: str = "score") -> str:
    """Writes a markdown table of final score and AUC per arm, with Welch's test.

    Args:
        title: the report's heading.
        results: arm name -> its runs' results (from :func:`run_arm`).
        path: the markdown file.
        paper: arm name -> the paper's (mean, CI) final score, if it gives one.
        metric: what the score is, for the table header.

    Returns:
        The markdown text.
    """
    lines = [f"# {title}", "", f"| arm | seeds | final {metric} | AUC | paper final |",
             "|---|---|---|---|---|"]
    for arm, runs in results.items():
        ref = paper.get(arm) if paper else None
        lines.append(f"| {arm} | {len(runs)} | {_mean_ci(runs, 'final_score')} | "
                     f"{_mean_ci(runs, 'auc')} | {f'{ref[0]} ± {ref[1]}' if ref else '-'} |")
    lines += ["", *_tests(results, ("final_score", "auc"))]
    everyone = [r for runs in results.values() for r in runs]
    if everyone and all("final_return" in r for r in everyone):
        # Not a paper statistic: at reduced scale success often stays at 0 in both arms,
        # and the true return still shows which way the arms differ.
        lines += ["", "Secondary, not in the paper's tables: the true episode return (Meta-World's "
                  "reward, up to 10 per step).", "", "| arm | seeds | final return | AUC of return |",
                  "|---|---|---|---|"]
        lines += [f"| {arm} | {len(runs)} | {_mean_ci(runs, 'final_return')} | "
                  f"{_mean_ci(runs, 'auc_return')} |" for arm, runs in results.items()]
        lines += ["", *_tests(results, ("final_return", "auc_return"))]
    lines += ["", "Commands:", ""]
    lines += [f"    {r['command']}" for runs in results.values() for r in runs]
    figure = path.with_suffix(".png")
    if plot_report(title, results, figure, metric):
        lines[2:2] = [f"![curves]({figure.name})", ""]
    text = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return text


def mean_curve(runs: list[dict], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps, mean and 95% half-width (``ci95_curve``) of the runs' ``key`` curve, cut to the
    shortest run."""
    length = min(len(r[key]) for r in runs)
    stacked = np.array([r[key][:length] for r in runs], dtype=float)
    return np.asarray(runs[0]["steps"][:length]), stacked.mean(0), ci95_curve(stacked)


def plot_report(title: str, results: dict[str, list[dict]], path: Path, metric: str) -> bool:
    """Learning curves with 95% bands per arm: the score, and beside it the true return
    where the runs have one. Returns False (and writes nothing) when no run has a curve."""
    curved = {arm: [r for r in runs if "steps" in r] for arm, runs in results.items()}
    curved = {arm: runs for arm, runs in curved.items() if runs}
    if not curved:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("scores", metric)]
    if all("returns" in r for runs in curved.values() for r in runs):
        panels.append(("returns", "true episode return"))
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4), squeeze=False)
    for ax, (key, label) in zip(axes[0], panels, strict=True):
        for arm, runs in curved.items():
            steps, mean, half = mean_curve(runs, key)
            ax.plot(steps, mean, label=f"{arm} (n={len(runs)})")
            ax.fill_between(steps, mean - half, mean + half, alpha=0.2)
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        if "%" in label:  # the whole range: a flat 0 reads as "never succeeded"
            ax.set_ylim(-2, 102)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _mean_ci(runs: list[dict], key: str) -> str:
    values = [r[key] for r in runs]
    return f"{np.mean(values):.1f} ± {ci95(values):.1f}" if values else "-"


def _tests(results: dict[str, list[dict]], keys: tuple[str, ...]) -> list[str]:
    """Welch's test of every arm against the first (the baseline), one line per key."""
    arms, lines = list(results), []
    for arm in arms[1:]:
        if min(len(results[arm]), len(results[arms[0]])) < 2:
            lines.append(f"{arm} vs {arms[0]}: too few seeds for a test.")
            continue
        for what in keys:
            treat, base = ([r[what] for r in results[a]] for a in (arm, arms[0]))
            lines.append(f"Welch p ({arm} > {arms[0]}, {what.replace('_score', '')}): "
                         f"one-sided {welch_test(treat, base):.3f}, two-sided "
                         f"{welch_test(treat, base, 'two-sided'):.3f}  ")
    return lines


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
        done = list(pool.map(lambda j: (j[0], j[1], run_arm("pebble.py", *j[2:])), jobs))
    for task in args.tasks:
        by_arm = {arm: [r for t, a, r in done if t == task and a == arm] for arm in ARMS}
        title = f"Meta-World {task}, {args.scale} preset" + (
            f", {args.steps:,} env steps (reduced)" if args.steps else "")
        print(report(title, by_arm, args.out / schedule / f"{task}.md", PAPER.get(task),
                     "success rate (%)"))


if __name__ == "__main__":
    main()
