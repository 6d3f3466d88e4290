"""End-to-end wall time of whole runs that ran side by side, compared at equal env steps.

    python benchmarks/end_to_end.py before=/path/to/run_a after=/path/to/run_b --out results/speed/end_to_end.md

Issue "Speed", point 5. Start the runs together (two processes, one thread each, as the
experiment grids run seeds), each from its own checkout, then point this script at their
folders. From each run's ``metrics.csv`` (every row carries its wall-clock time) and
``summary.json`` (the run's wall time) it gives:

- the total wall time of each run;
- the time each run took to reach every evaluation step, and the ratio of the two;
- the ratio at the *overlap step*: the last evaluation step that every run reached while
  all of them were running (every one started, none ended). After the first run ends, the others have the cores to
  themselves (or share them with whatever was started next), so only times up to that
  step compare like with like;
- the SDP phases' own timers where the runs logged them (pre-training, agent update).

It reads finished runs only and runs nothing itself; the commands that made the runs go
into the report through ``--command``.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
import time
from pathlib import Path


def _run(folder: Path) -> dict:
    """A finished run's start and end (epoch seconds), its eval steps' times and timers."""
    summary = json.loads((folder / "summary.json").read_text())
    with (folder / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{folder}/metrics.csv holds no rows.")
    end = max(float(r["wall_time"]) for r in rows)
    start = end - float(summary["wall_time_s"])
    evals: dict[int, float] = {}
    for r in rows:
        if r["key"] == "eval/score":
            step, t = int(r["step"]), float(r["wall_time"]) - start
            if step in evals or t < -1.0:  # a resumed run appends to metrics.csv
                sys.exit(f"{folder}: evaluation step {step} is logged twice or before the run's "
                         "start (a resumed run?); give runs that ran from start to end in one go.")
            evals[step] = t
    # The random steps' evaluations are written together when they end: keep the last.
    steps = sorted(evals)
    evals = {s: evals[s] for s, later in zip(steps, steps[1:] + [None], strict=True)
             if later is None or evals[later] - evals[s] > 1.0}
    timers = {r["key"].removeprefix("time/"): float(r["value"]) for r in rows
              if r["key"] in ("time/pretrain", "time/agent_update")}
    return {"start": start, "end": end, "total": end - start, "evals": evals, "timers": timers,
            "steps": int(summary["steps"])}


def report(runs: dict[str, dict], commands: list[str], argv: list[str]) -> str:
    names = list(runs)
    base = names[0]
    first_end = min(r["end"] for r in runs.values())
    last_start = max(r["start"] for r in runs.values())
    common = sorted(set.intersection(*(set(r["evals"]) for r in runs.values())))
    overlap = [s for s in common  # every run had started and none had ended
               if all(last_start - 1.0 <= r["start"] + r["evals"][s] <= first_end + 1.0
                      for r in runs.values())]
    lines = ["# End-to-end wall time, runs side by side", "",
             f"Command: `python benchmarks/end_to_end.py {shlex.join(argv)}` "
             f"({time.strftime('%Y-%m-%d %H:%M')}). The runs:", ""]
    lines += [f"    {c}" for c in commands] or ["    (not given)"]
    lines += ["", "| run | env steps | total wall time (min) | " + " | ".join(
        f"{k} (s)" for k in ("pretrain", "agent_update")) + " |", "|---|---|---|---|---|"]
    for name, r in runs.items():
        lines.append(f"| {name} | {r['steps']} | {r['total'] / 60:.1f} | "
                     + " | ".join(f"{r['timers'].get(k, float('nan')):.1f}"
                                  for k in ("pretrain", "agent_update")) + " |")
    if overlap:
        step = overlap[-1]
        ratios = ", ".join(f"{n} {runs[n]['evals'][step] / runs[base]['evals'][step]:.2f}"
                           for n in names[1:])
        lines += ["", f"**At the overlap step {step}** (the last evaluation every run reached "
                  f"while all ran): {base} took {runs[base]['evals'][step] / 60:.1f} min; "
                  f"time relative to {base}: {ratios}."]
    lines += ["", "Minutes to reach each evaluation step (the first row is the end of the "
              "random steps, whose evaluations are written together):", "",
              "| env step | " + " | ".join(names) + " | " + " | ".join(
                  f"{n} / {base}" for n in names[1:]) + " | all running |",
              "|---|" + "---|" * (2 * len(names))]
    for s in common:
        t = [runs[n]["evals"][s] for n in names]
        lines.append(f"| {s} | " + " | ".join(f"{x / 60:.1f}" for x in t) + " | "
                     + " | ".join(f"{x / t[0]:.2f}" for x in t[1:])
                     + f" | {'yes' if s in overlap else 'no'} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", metavar="NAME=FOLDER",
                        help="finished run folders, the first is the reference")
    parser.add_argument("--command", action="append", default=[],
                        help="a command that made one of the runs (repeat, one per run)")
    parser.add_argument("--out", type=Path, default=None, help="write the report here too")
    args = parser.parse_args(argv)
    runs = {}
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        path = Path(folder)
        if not sep or not all((path / f).is_file() for f in ("summary.json", "metrics.csv")):
            parser.error(f"{spec!r}: give NAME=FOLDER with a finished run's folder "
                         "(it needs summary.json and metrics.csv)")
        if name in runs:
            parser.error(f"{name!r} names two runs; give each run its own name")
        runs[name] = _run(path)
        if not runs[name]["evals"]:
            parser.error(f"{path}/metrics.csv holds no evaluation (eval/score) rows")
    text = report(runs, args.command, argv if argv is not None else sys.argv[1:])
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
