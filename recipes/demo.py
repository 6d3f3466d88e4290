"""The demo: SDP + PEBBLE and PEBBLE on the same seed, side by side, one plot for both.

    python recipes/demo.py --cell a --seed 2 --learning-steps 45000  # what `make demo` runs
    python recipes/demo.py --cell a --learning-steps 100000  # cell A's whole window
    python recipes/demo.py --seed 1 --learning-steps 100000  # the cpu preset's window
    python recipes/demo.py fb.queries.teacher=mistake        # extra overrides, both arms

Each arm is ``recipes/pebble.py`` in its own process with one torch thread (two cores, two
runs), on ``dmc:cartpole-swingup`` with the scripted oracle teacher and the paper's 48
preferences. A progress bar per arm follows its ``metrics.csv``. At the end it prints both
final returns and the gap, and draws ``<out>/comparison_seed<seed>.png``: both learning
curves and the labels each arm had received, with the SAC oracle's committed curve behind
them; it prints where the plot and each arm's offline wandb run are. ``--cell a`` runs both arms with the
``fb.`` and ``sac.`` settings of ``experiments/studies/gain_cell_a.yaml`` (the reference
loop's settings, where the library's SDP + PEBBLE leaves the plateau and PEBBLE does not;
docs/results.md, "What carries SDP's gain") instead of the cpu preset's, in their own
folder. Re-running the same command resumes unfinished arms and skips finished ones (the
recipe's own behaviour); a failed arm's log tail is printed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from tqdm import tqdm

from sdp_torchrl.analysis import plot_runs_with_labels
from sdp_torchrl.recipes import study_overrides
from sdp_torchrl.training import read_metrics

ROOT = Path(__file__).resolve().parents[1]
ARMS = {"SDP + PEBBLE": "true", "PEBBLE": "false"}
# The SAC oracle's committed curve at the same schedule (50k random + 100k learning steps,
# cpu preset, true reward): how far the true reward gets SAC, drawn behind the two arms.
ORACLE = ROOT / "results" / "archive" / "sac_oracle" / "sac_oracle_cartpole-swingup_learning.json"
STUDIES = ROOT / "experiments" / "studies"


def cell_overrides(cell: str, studies: Path = STUDIES) -> list[str]:
    """The run settings (``fb.`` and ``sac.`` overrides) of a cell of the gain study,
    read from ``experiments/studies/gain_cell_<cell>.yaml`` (a cell written on cell A as its
    ``base`` gets A's settings with its own changes): the study file is their one home."""
    path = studies / f"gain_cell_{cell}.yaml"
    if not path.exists():
        cells = sorted(p.stem.removeprefix("gain_cell_") for p in studies.glob("gain_cell_*.yaml"))
        raise SystemExit(f"No cell {cell!r}: the gain study's cells are {cells}.")
    try:
        overrides = study_overrides(path.stem, studies)
    except ValueError as err:  # a base that is missing or leads back: the file's own words
        raise SystemExit(str(err)) from None
    return [o for o in overrides if o.startswith(("fb.", "sac."))]


def oracle_curve(seed: int, path: Path = ORACLE) -> tuple[str, list, list] | None:
    """The SAC oracle's committed curve (the same seed where it has one, else its first),
    as ``(legend, steps, scores)``; None, with a note, when the file is missing."""
    if not path.exists():
        print(f"[demo] no SAC oracle curve at {path}; the plot shows the two arms only")
        return None
    import json

    curves = json.loads(path.read_text())["curves"]
    key = str(seed) if str(seed) in curves else sorted(curves)[0]
    return (f"SAC oracle, true reward (seed {key})", curves[key]["steps"], curves[key]["score"])


def _last_step(run_dir: Path) -> int:
    """The last env step a run has logged (0 before its first row)."""
    try:
        steps = [int(line.split(",", 1)[0]) for line in
                 (run_dir / "metrics.csv").read_text().splitlines()[1:] if line]
    except FileNotFoundError:
        return 0
    return max(steps, default=0)


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--random-steps", type=int, default=50_000,
                        help="the sub-optimal data (SDP) and the seed steps (PEBBLE)")
    parser.add_argument("--learning-steps", type=int, default=40_000,
                        help="env steps after the random steps (the cpu preset: 100000)")
    # The preset's frequency (5% of its 100k window); the demo's short window keeps it, so
    # its 48 labels are spent by 30k learning steps.
    parser.add_argument("--feedback-frequency", type=int, default=5_000,
                        help="env steps between feedback sessions (the cpu preset: 5000)")
    parser.add_argument("--cell", default=None,
                        help="a cell of the gain study (a: the reference loop's settings) "
                             "instead of the cpu preset; default out: runs/demo/cell_<cell>")
    parser.add_argument("--out", type=Path, default=None, help="default: runs/demo")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for both arms")
    args = parser.parse_args(argv)
    settings = cell_overrides(args.cell) if args.cell else []
    if args.out is None:
        args.out = ROOT / "runs" / "demo"
        if args.cell:
            args.out = args.out / f"cell_{args.cell}"
    total = args.random_steps + args.learning_steps
    runs, procs, bars = {}, {}, {}
    for position, (name, sdp) in enumerate(ARMS.items()):
        run_dir = args.out / f"{'sdp_pebble' if sdp == 'true' else 'pebble'}_seed{args.seed}"
        run_dir.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, str(ROOT / "recipes" / "pebble.py"),
               "env_id=dmc:cartpole-swingup", f"seed={args.seed}", "feedback=preference",
               f"sdp={sdp}", "fb.queries.budget=48", "scale=cpu",
               f"fb.schedule.random_steps={args.random_steps}",
               f"fb.schedule.learning_steps={args.learning_steps}",
               f"fb.schedule.feedback_frequency={args.feedback_frequency}", "eval_every=10000",
               "eval_episodes=5", "threads=1", "progress=false", f"run_dir={run_dir}",
               *settings, *args.overrides]
        log = open(run_dir / "demo.log", "a")  # noqa: SIM115 - closed with the process
        procs[name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), log)
        runs[name] = run_dir
        bars[name] = tqdm(total=total, desc=f"{name:>12}", unit="step", position=position,
                          dynamic_ncols=True)
    print(f"[demo] two runs side by side: {', '.join(str(p) for p in runs.values())}",
          flush=True)
    while any(proc.poll() is None for proc, _ in procs.values()):
        for name, bar in bars.items():
            bar.n = min(_last_step(runs[name]), total)
            bar.refresh()
        time.sleep(2)
    failed = []
    for name, (proc, log) in procs.items():
        log.close()
        bars[name].n = min(_last_step(runs[name]), total)
        bars[name].close()
        if proc.returncode != 0:
            failed.append(name)
            tail = (runs[name] / "demo.log").read_text().splitlines()[-15:]
            print(f"[demo] {name} failed (exit {proc.returncode}); the end of "
                  f"{runs[name] / 'demo.log'}:\n" + "\n".join(tail), file=sys.stderr)
    if failed:
        raise SystemExit(1)
    finals = {name: float(read_metrics(run_dir)["eval/score"][1][-1])
              for name, run_dir in runs.items()}
    plot = plot_runs_with_labels(
        runs, args.out / f"comparison_seed{args.seed}.png",
        title=f"cartpole-swingup, 48 preferences, seed {args.seed}"
              + (f", cell {args.cell}" if args.cell else ""),
        reference=oracle_curve(args.seed))
    gap = finals["SDP + PEBBLE"] - finals["PEBBLE"]
    for name, final in finals.items():
        print(f"[demo] {name:>12}: final return {final:.1f}")
    print(f"[demo] gap (SDP + PEBBLE minus PEBBLE): {gap:+.1f}")
    print(f"[demo] plot: {plot}")
    for name, run_dir in runs.items():
        offline = sorted((run_dir / "wandb").glob("offline-run-*"))
        if offline:
            print(f"[demo] {name} wandb run (offline): {offline[-1]}; upload it with "
                  f"`wandb sync {offline[-1]}`")
    return {**finals, "gap": gap}


if __name__ == "__main__":
    main()
