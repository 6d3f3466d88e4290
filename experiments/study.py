"""A study: one or more experiment grids run in order, snapshotted into ``results/``, reported.

    python experiments/study.py headline_preference --seeds 0 1 2 3 4 --jobs 2
    python experiments/study.py ablations --grids ablation_phases --seeds 0
    python experiments/study.py headline_preference --report-only      # tables and plots again
    python experiments/study.py --list                                  # every study
    python experiments/study.py --summary      # every study's comparisons, beside the paper's

A study is ``experiments/studies/<name>.yaml``: a title, its seeds, and the grids it runs,
each an experiment config (``experiments/<grid>.yaml``) with the Hydra overrides that pick
the study's slice of it (``scale=cpu method=pebble env_id=dmc:cartpole-swingup``). A study
that is another with a few settings changed names it as its ``base`` and lists only the
changed ``overrides`` (:func:`on_base`). Each grid is one Hydra multirun of the grid's
recipe (``recipes/pebble.py``, ``sac.py`` or ``transfer.py``) on the joblib pool,
``SDP_JOBS`` processes with one torch thread each.

Runs go to ``runs/studies/<name>/<grid>/...`` (the grid's own folder layout), so two studies
that slice one grid differently never share a run folder. Re-running a study skips finished
runs and resumes crashed ones from their checkpoints; a run whose whole resolved config
matches a finished run of the same study (an arm two grids share) copies it (``reuse``).

While a grid runs, and when it ends, every finished run's ``config.yaml``, ``metrics.csv``
and ``summary.json`` are copied to ``results/studies/<name>/runs/<grid>/`` (a few KB per
run; commit them yourself: ``git add results/studies/<name> && git commit``), and
``experiments/report.py`` writes the grid's table, curves and bars from that copy to
``results/studies/<name>/``. ``README.md`` there gives the exact commands and the code that
made the runs.

The snapshots carry a study across machines: before a grid starts, they are put back under
``runs/studies/_snapshots/<name>/``, where ``reuse`` finds them. A run is taken from a
snapshot only when its resolved config matches, ``code_version`` (the content of ``src/`` and
``recipes/``) included, so resume a study on another machine from a checkout of the commit
the README names, or of any later commit that left those two folders as they were.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from sdp_torchrl.envs import get_task
from sdp_torchrl.recipes import merged_grid_overrides, study_chain
from sdp_torchrl.training import busy_warning, machine_load, phase_steps

ROOT = Path(__file__).resolve().parents[1]

STUDIES = ROOT / "experiments" / "studies"
RESULTS = ROOT / "results" / "studies"
RUNS = Path("runs") / "studies"  # under --workdir, where the recipes run
RESTORED = RUNS / "_snapshots"
GRID_RUNS = "runs/experiments/"  # how every grid's own folders start
# A run's small files; summary.json last, since it marks the copy as a finished run.
_KEPT = ("config.yaml", "metrics.csv", "REUSED_FROM", "summary.json")
SNAPSHOT_EVERY_S = 60


@dataclass(frozen=True)
class Export:
    """A policy checkpoint a grid reads (``prior_policy=``, ``high_quality_policy=``),
    exported once from a committed ``recipes/sac.py`` run (``sdp_torchrl.data.export_policy``)."""

    run: str
    to: str


@dataclass(frozen=True)
class Grid:
    """One experiment grid of a study and the overrides that slice it."""

    grid: str
    overrides: tuple[str, ...] = ()
    join: tuple[str, ...] = ()  # grids of the same study whose runs join this grid's report


@dataclass(frozen=True)
class Study:
    """``experiments/studies/<name>.yaml``, read by :func:`load_study`."""

    name: str
    title: str
    seeds: tuple[int, ...]
    grids: tuple[Grid, ...]
    out: Path  # results/studies/<folder>
    note: str = ""
    exports: tuple[Export, ...] = field(default=())
    label: str = ""  # a variant's name (--label): its runs and results lie apart
    extra: tuple[str, ...] = ()  # the variant's overrides of every grid (--extra)

    @property
    def folder(self) -> str:
        """``<name>``, or ``<name>_<label>`` for a variant run with other settings."""
        return f"{self.name}_{self.label}" if self.label else self.name

    def variant(self, label: str, extra: list[str]) -> Study:
        """The study with ``extra`` overrides in its own folders, ``<name>_<label>``."""
        return dataclasses.replace(self, label=label, extra=tuple(extra),
                                   out=self.out.parent / f"{self.name}_{label}")


def study_names(studies: Path = STUDIES) -> list[str]:
    return sorted(p.stem for p in studies.glob("*.yaml"))


def load_study(name: str, studies: Path = STUDIES, results: Path = RESULTS) -> Study:
    """Reads and checks ``<studies>/<name>.yaml`` and the studies it is written on
    (:func:`sdp_torchrl.recipes.study_chain`); its results go to ``<results>/<name>``.

    Raises:
        SystemExit: naming the problem and the fix, for an unknown study or base, a circle
            of bases, an unknown key or a grid without its experiment config.
    """
    try:
        chain = study_chain(name, studies)
    except ValueError as err:
        sys.exit(str(err))
    for path, raw in chain:
        unknown = set(raw) - {"title", "seeds", "grids", "note", "exports", "base", "overrides"}
        if unknown:
            sys.exit(f"{path}: unknown keys {sorted(unknown)}; a study has title, seeds, grids, "
                     "note and exports, or a base and its overrides.")
    path, raw = chain[-1]
    study = own_grids(path.stem, raw, path, results)
    for path, raw in reversed(chain[:-1]):
        study = on_base(study, path.stem, raw, path, results)
    grids = tuple(dataclasses.replace(grid, overrides=overrides)
                  for grid, overrides in zip(study.grids, merged_grid_overrides(chain), strict=True))
    return dataclasses.replace(study, grids=grids)


def own_grids(name: str, raw: dict, path: Path, results: Path) -> Study:
    """The study ``raw`` (read from ``path``) that lists its own grids."""
    if "overrides" in raw:
        sys.exit(f"{path}: top-level `overrides` change a `base` study; without a base, give "
                 "each grid its overrides under `grids`.")
    grids = []
    for entry in raw.get("grids") or []:
        grid = Grid(grid=entry["grid"], overrides=tuple(entry.get("overrides") or ()),
                    join=tuple(entry.get("join") or ()))
        if not (ROOT / "experiments" / f"{grid.grid}.yaml").exists():
            sys.exit(f"{path}: grid {grid.grid!r} has no experiments/{grid.grid}.yaml.")
        _check_overrides(path, grid.grid, grid.overrides)
        grids.append(grid)
    if not grids:
        sys.exit(f"{path}: a study needs at least one grid under `grids`.")
    return Study(name=name, title=str(raw.get("title", name)),
                 seeds=tuple(int(s) for s in raw.get("seeds", (0, 1, 2))), grids=tuple(grids),
                 out=Path(results) / name, note=str(raw.get("note", "")).strip(),
                 exports=tuple(Export(**e) for e in raw.get("exports") or ()))


def _check_overrides(path: Path, grid: str, overrides: tuple[str, ...]) -> None:
    for option in overrides:
        if option.split("=", 1)[0] in ("seed", "run_dir", "reuse", "prior_dir"):
            sys.exit(f"{path}: {grid}'s override {option!r} sets what the study "
                     "sets itself (seeds: the study's `seeds`; folders: runs/studies/).")


def on_base(base: Study, name: str, raw: dict, path: Path, results: Path) -> Study:
    """The study ``raw`` (read from ``path``) written as its ``base`` study: its grids
    (their overrides merged by :func:`load_study`, through
    :func:`sdp_torchrl.recipes.merged_grid_overrides`), ``note`` before the base's note,
    ``seeds`` and ``exports`` the base's unless given.

    Raises:
        SystemExit: for a study that gives both a base and its own grids, or an override
            of what the study sets itself.
    """
    if "grids" in raw:
        sys.exit(f"{path}: a study with a `base` runs the base's grids; list only the "
                 "settings it changes, under `overrides`.")
    for grid in base.grids:
        _check_overrides(path, grid.grid, tuple(str(o) for o in raw.get("overrides") or ()))
    note = " ".join(part for part in (str(raw.get("note", "")).strip(), base.note) if part)
    return Study(name=name, title=str(raw.get("title", name)),
                 seeds=tuple(int(s) for s in raw.get("seeds", base.seeds)), grids=base.grids,
                 out=Path(results) / name, note=note,
                 exports=(tuple(Export(**e) for e in raw["exports"] or ()) if "exports" in raw
                          else base.exports))


def _grid_config(grid: str) -> dict:
    return yaml.safe_load((ROOT / "experiments" / f"{grid}.yaml").read_text())


def recipe_of(grid: str) -> str:
    """The recipe a grid runs: the first entry of its ``defaults`` (``pebble``, ``sac``,
    ``transfer``), which names the recipe's config."""
    first = _grid_config(grid)["defaults"][0]
    return first if isinstance(first, str) else next(iter(first.values()))


def scale_of(grid: Grid) -> str:
    """The scale the study runs the grid at: its ``scale=`` override, else the grid's."""
    for option in grid.overrides:
        if option.startswith("scale="):
            return option.split("=", 1)[1]
    return str(_grid_config(grid.grid).get("scale", "paper"))


def folders(study: Study, grid: str) -> list[str]:
    """The grid's folder keys (``run_dir``, the transfer grid's ``prior_dir``) moved from
    ``runs/experiments/`` to ``runs/studies/<study>/``, as quoted Hydra overrides (quoted,
    so Hydra keeps the grid's interpolations)."""
    out = []
    for key, value in _grid_config(grid).items():
        if key != "reuse" and isinstance(value, str) and value.startswith(GRID_RUNS):
            moved = f"{RUNS.as_posix()}/{study.folder}/" + value[len(GRID_RUNS):]
            out.append(f"{key}='{moved}'")
    return out


def grid_command(study: Study, grid: Grid, seeds: list[int], extra: list[str]) -> list[str]:
    """The Hydra multirun command of one grid of the study; ``extra`` comes last, so a
    smoke run's short schedule wins."""
    # Grids whose recipe copies finished runs (pebble's) name their search folder: the
    # study's runs, its restored snapshots included. The SAC and transfer recipes have none.
    reuse = [f"reuse={RUNS.as_posix()}"] if "reuse" in _grid_config(grid.grid) else []
    return [sys.executable, str(ROOT / "recipes" / f"{recipe_of(grid.grid)}.py"),
            "--config-dir", str(ROOT / "experiments"), "--config-name", grid.grid, "-m",
            *grid.overrides, f"seed={','.join(map(str, seeds))}", *folders(study, grid.grid),
            *reuse, f"hydra.sweep.dir={RUNS.as_posix()}/{study.folder}/hydra/{grid.grid}",
            *study.extra, *extra]


def _copy_run(source: Path, target: Path) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for name in _KEPT:
        if (source / name).exists():
            shutil.copy2(source / name, target / name)


def restore(study: Study, grid: str, workdir: Path) -> int:
    """Puts the grid's committed snapshots under ``<workdir>/runs/studies/_snapshots``, where
    ``reuse`` copies one into a run whose resolved config matches it; how many it put."""
    source, count = study.out / "runs" / grid, 0
    for summary in sorted(source.rglob("summary.json")):
        target = workdir / RESTORED / study.folder / grid / summary.parent.relative_to(source)
        if not (target / "summary.json").exists():
            _copy_run(summary.parent, target)
            count += 1
    return count


def snapshot(study: Study, grid: str, workdir: Path) -> int:
    """Copies the small files of the grid's finished runs to ``results/studies/<study>/runs/
    <grid>``; how many finished runs the snapshot holds.

    A run copied from its own restored snapshot is skipped (that snapshot is already there);
    a run copied from another grid's run (a shared arm) is kept, so each grid's folder holds
    every arm its report compares.
    """
    source = workdir / RUNS / study.folder / grid
    for summary in sorted(source.rglob("summary.json")):
        run = summary.parent.relative_to(source)
        origin = summary.parent / "REUSED_FROM"
        if origin.exists():
            # The recipes run in the workdir, so a relative origin is relative to it.
            origin = workdir / origin.read_text().strip()
            if origin.resolve() == (workdir / RESTORED / study.folder / grid / run).resolve():
                continue
        _copy_run(summary.parent, study.out / "runs" / grid / run)
    return len(list((study.out / "runs" / grid).rglob("summary.json")))


def export_policies(study: Study, workdir: Path) -> None:
    """Writes each of the study's policy checkpoints once (under the workdir)."""
    for export in study.exports:
        target = workdir / export.to
        if target.exists():
            continue
        run = ROOT / export.run
        if not (run / "summary.json").exists():
            sys.exit(f"Study {study.name} needs the finished SAC run {export.run} to export "
                     f"{export.to}; it is missing (restore it with `git checkout -- "
                     f"{export.run}`, or leave the grid that reads it out with --grids).")
        target.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(ROOT / "experiments" / "export_policy.py"),
                        str(run), str(target)], check=True, cwd=workdir)


def run_grid(command: list[str], study: Study, grid: str, workdir: Path, env: dict) -> int:
    """Runs one grid's multirun, snapshotting finished runs every minute; its exit code."""
    proc = subprocess.Popen(command, cwd=workdir, env=env)
    while True:
        try:
            return proc.wait(timeout=SNAPSHOT_EVERY_S)
        except subprocess.TimeoutExpired:
            snapshot(study, grid, workdir)  # a stopped machine loses no finished run


def report(study: Study, grid: Grid) -> None:
    """``experiments/report.py`` on the grid's snapshot, into ``results/studies/<study>/``."""
    scale = scale_of(grid)
    runs = study.out / "runs" / grid.grid / scale
    if not runs.is_dir():
        print(f"[study] {grid.grid}: no finished run at {scale} scale yet; no report", flush=True)
        return
    join = ["--join", *grid.join] if grid.join else []
    import report as reporting  # experiments/report.py, beside this file

    # In this process (a report's own process would import torch and matplotlib again),
    # from the checkout's root: the report records its command with these relative paths.
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        reporting.main([grid.grid, "--scale", scale, "--runs", os.path.relpath(runs, ROOT),
                        "--out", os.path.relpath(study.out, ROOT), *join])
    finally:
        os.chdir(here)


def _shown(command: list[str]) -> str:
    return shlex.join(command).replace(sys.executable, "python").replace(str(ROOT) + "/", "")


def write_readme(study: Study) -> Path:
    """``results/studies/<study>/README.md``: what the study is, its commands and its code."""
    lines = [f"# {study.title}", ""]
    if study.note:
        lines += [study.note, ""]
    variant = (f" --label {study.label} --extra {shlex.join(study.extra)}" if study.label
               else "")
    lines += [f"All of it, resumable: `python experiments/study.py {study.name} --seeds "
              f"{' '.join(map(str, study.seeds))} --jobs 2{variant}`. The grids, in order "
              f"(`SDP_JOBS=2`, one thread per run):", ""]
    lines += [f"    {_shown(grid_command(study, g, list(study.seeds), []))}" for g in study.grids]
    configs = [yaml.safe_load(c.read_text()) for c in (study.out / "runs").rglob("config.yaml")]
    # Runs made before code_commit existed name their commit in code_version.
    commits = sorted({str(c.get("code_commit", c.get("code_version"))) for c in configs})
    if commits:
        # A tree-hash code_version matches any commit with the same src/ and recipes/; an
        # older run's (a commit) matches only that commit.
        by_tree = all(str(c.get("code_version", "")).startswith("tree-") for c in configs)
        later = (", or of a later one whose `src/` and `recipes/` are unchanged." if by_tree
                 else "; only that commit matches, since these runs name their code by commit.")
        lines += ["", f"The runs were made by the code of commit "
                  f"{', '.join(f'`{v}`' for v in commits)}. A run is taken from a snapshot only "
                  "by the same code (`code_version` in its config: the content of `src/` and "
                  "`recipes/`), so resume on another machine from a checkout of that commit "
                  "(`git worktree add <dir> <commit>`, then copy this folder and the newest "
                  f"`experiments/study.py` into it){later}"]
    lines += speed_lines(study)
    lines += ["", "Tables: `<grid>_<scale>.md` / `.tex`; curves `<grid>_<scale>_<task>.png`; "
              "bars `<grid>_<scale>_bars.png`, `_auc_bars.png`. `runs/` holds each finished "
              "run's config and metrics (commit it: it is what a fresh machine resumes from "
              "and reports from)."]
    study.out.mkdir(parents=True, exist_ok=True)
    path = study.out / "README.md"
    path.write_text("\n".join(lines) + "\n")
    return path


SLOW = 0.7  # a run under this share of the study's fastest feedback phase is flagged


def feedback_speed(run_dir: Path) -> tuple[float | None, dict]:
    """A finished run's feedback-phase env steps/s and its ``speed`` record (empty for runs
    made before summaries had one: their rate comes from ``metrics.csv``'s
    ``time/feedback_phase``)."""
    summary = json.loads((run_dir / "summary.json").read_text())
    record = summary.get("speed") or {}
    rate = record.get("env_steps_per_s", {}).get("feedback_phase")
    if rate is None and (run_dir / "metrics.csv").exists():
        times = [float(r["value"]) for r in csv.DictReader(open(run_dir / "metrics.csv"))
                 if r["key"] == "time/feedback_phase"]
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
        feedback = config.get("resolved_feedback")
        if times and feedback and "env_id" in config:
            steps = phase_steps(feedback, int(summary["steps"]),
                                get_task(config["env_id"]).episode_length)
            rate = steps.get("feedback_phase", 0) / times[-1] if times[-1] > 0 else None
    return rate, record


def speed_lines(study: Study) -> list[str]:
    """The README's speed table: each finished run's feedback-phase env steps/s and the
    machine's load at its start and end, flagging runs under 70% of the fastest."""
    rows = []
    for summary in sorted((study.out / "runs").rglob("summary.json")):
        if (summary.parent / "REUSED_FROM").exists():
            continue  # copied from another run: its speed is that run's
        rate, record = feedback_speed(summary.parent)
        rows.append((summary.parent.relative_to(study.out / "runs"), rate, record))
    rates = [r for _, r, _ in rows if r]
    if not rates:
        return []
    fastest = max(rates)
    lines = ["", "## Speed", "",
             f"Feedback-phase env steps/s of each run (its sessions, evaluations and checkpoints "
             f"included) and the machine's 1-minute load at the run's start and end. Runs under "
             f"{SLOW:.0%} of the fastest ({fastest:.1f}/s) are flagged: they shared their cores "
             "with other work. For full speed, run a study on otherwise idle cores with "
             "`--jobs` no more than the cores (one torch thread a run); the study warns at "
             "start when the machine is already busy.", "",
             "| run | env steps/s | load at start | load at end | |", "|---|---|---|---|---|"]
    for path, rate, record in rows:
        flag = "**slow**" if rate and rate < SLOW * fastest else ""
        shown = f"{rate:.1f}" if rate else "-"
        lines.append(f"| {path} | {shown} | {record.get('load_start', '-')} | "
                     f"{record.get('load_end', '-')} | {flag} |")
    return lines


def _paper_label(arm) -> str:
    """The paper table's name of a baseline arm (``r-pebble``, ``deep-tamer``, ``rune``)."""
    method, feedback = arm[0], arm[1]
    return "r-pebble" if (method, feedback) == ("pebble", "scalar") else method.replace("_", "-")


def _budget(runs, row) -> int:
    """The label budget of a row's baseline runs (their resolved feedback config)."""
    run = next(r for r in runs if r.env_id == row.env_id and r.arm == row.baseline)
    fb = yaml.safe_load((run.run_dir / "config.yaml").read_text()).get("resolved_feedback", {})
    return int(fb.get("queries", fb).get("budget", 0))


def _protocol(runs, row, scale: str) -> str:
    """A row's preset and schedule, as its baseline runs ran: ``cpu preset, 150k env steps
    (100k learning)``."""
    run = next(r for r in runs if r.env_id == row.env_id and r.arm == row.baseline)
    steps = json.loads((run.run_dir / "summary.json").read_text()).get("steps")
    fb = yaml.safe_load((run.run_dir / "config.yaml").read_text()).get("resolved_feedback", {})
    learning = (fb.get("schedule") or {}).get("learning_steps")
    if steps is None:  # a run that crashed before its summary's step count was written
        return f"{scale} preset"
    return f"{scale} preset, {int(steps) // 1000}k env steps" + (
        f" ({int(learning) // 1000}k learning)" if learning else "")


def summary(results: Path = RESULTS) -> str:
    """Every study's comparisons in one table and one figure beside the paper's rows:
    ``<results>/README.md`` and ``summary.png``, from the snapshots alone; returns the text."""
    from report import comparisons  # experiments/report.py, beside this file

    from sdp_torchrl.analysis import arm_title, headline_bars, load_runs, paper_final

    lines = ["# Every study: the comparisons", "",
             "Written by `python experiments/study.py --summary` from the snapshots under "
             "`<study>/runs/`; each study's own reports (with their commands) lie in its folder. "
             "mean ± 1.96·std(ddof=0)/√n; p: Welch's test, one-sided (SDP arm > base arm).", "",
             "| study | grid | task | base arm | SDP arm | n | final, base | final, SDP | "
             "p (final) | AUC p | learning AUC p | paper: base, SDP |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    bars = []
    for runs_dir in sorted(results.glob("*/runs/*/*")):
        study, grid, scale = runs_dir.parts[-4], runs_dir.parts[-2], runs_dir.parts[-1]
        runs = load_runs(runs_dir)
        for row in comparisons(runs) if runs else []:
            task = row.env_id.split(":", 1)[1]
            paper = paper_final(task, row.baseline[1], _paper_label(row.baseline),
                                _budget(runs, row))
            fmt = "{0[0]:.1f} ± {0[1]:.1f}".format
            lines.append(
                f"| [{study}]({study}/README.md) | {grid} ({scale}) | {task} | "
                f"{arm_title(row.baseline)} | {arm_title(row.treatment)} | "
                f"{row.n_baseline} / {row.n_treatment} | {fmt(row.final['baseline'])} | "
                f"{fmt(row.final['treatment'])} | {row.p_final['greater']:.3f} | "
                f"{row.p_auc['greater']:.3f} | {row.p_learning_auc['greater']:.3f} | "
                f"{'-' if paper is None else f'{paper[0]:.1f}, {paper[2]:.1f}'} |")
            if len(row.baseline) == 3:  # an ablation's arms have no paper row to stand beside
                # The study names the variant: two studies of one comparison differ in it.
                # The paper's row stands beside a study only where the study runs the
                # paper's protocol (its preset); a cpu study's schedule is another experiment.
                bars.append({"label": f"{arm_title(row.baseline)}, {task}\n{study}\n"
                                      f"{_protocol(runs, row, scale)}",
                             "ours": (*row.final["baseline"], row.n_baseline,
                                      *row.final["treatment"], row.n_treatment),
                             "paper": paper if scale == "paper" else None})
    if bars:
        note = ("The paper's bars (pale) stand only beside a study run at the paper preset; "
                "the cpu-preset studies run a shorter schedule with smaller networks, so their "
                "paper row is in the table, not the figure.")
        headline_bars(bars, results / "summary.png", title="Final return of every study",
                      note=note)
        lines += ["", "![final returns of every study](summary.png)", "",
                  "`summary.png`: each comparison's final return, mean with its 95% interval, "
                  "under each group its preset, steps and n (base / SDP). " + note]
    results.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    (results / "README.md").write_text(text)
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", nargs="?", help="the study (experiments/studies/<name>.yaml)")
    parser.add_argument("--list", action="store_true", help="list the studies and stop")
    parser.add_argument("--summary", action="store_true",
                        help="only write <results>/README.md and summary.png: every study's "
                             "comparisons beside the paper's rows")
    parser.add_argument("--grids", nargs="+", default=None, help="only these grids of the study")
    parser.add_argument("--seeds", nargs="+", type=int, default=None,
                        help="default: the study's seeds")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel (SDP_JOBS)")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite the snapshots and reports from the finished runs")
    parser.add_argument("--extra", nargs="*", default=[],
                        help="more Hydra overrides for every grid; with --label, a variant of "
                             "the study in its own folders (without, a smoke run's: only with "
                             "--results elsewhere)")
    parser.add_argument("--label", default="",
                        help="runs the study with --extra as the variant <name>_<label>, in "
                             "runs/studies/<name>_<label> and results/studies/<name>_<label>")
    parser.add_argument("--workdir", type=Path, default=ROOT,
                        help="where the grids run: their runs/studies folder lies here")
    parser.add_argument("--studies", type=Path, default=STUDIES, help=argparse.SUPPRESS)
    parser.add_argument("--results", type=Path, default=RESULTS,
                        help="where <name>/ with the snapshots and reports goes")
    args = parser.parse_args(argv)
    if args.summary:
        print(summary(args.results))
        return
    if args.list or not args.name:
        for name in study_names(args.studies):
            print(f"{name}: {load_study(name, args.studies).title}")
        return
    study = load_study(args.name, args.studies, args.results.resolve())
    extra = args.extra
    if args.label:
        study, extra = study.variant(args.label, args.extra), []
    elif args.extra and args.results.resolve() == RESULTS.resolve():
        # A run's folder does not encode its settings: a run with other settings in the
        # study's own folders would stand for the study's, and the next call would skip it.
        sys.exit("--extra changes the runs: give the variant a name with --label (its runs "
                 "and results then lie in <name>_<label>), or --results elsewhere for a smoke run.")
    known = [g.grid for g in study.grids]
    if args.grids and not set(args.grids) <= set(known):
        sys.exit(f"Study {study.name} has the grids {known}, not {sorted(set(args.grids) - set(known))}.")
    grids = [g for g in study.grids if not args.grids or g.grid in args.grids]
    seeds = args.seeds if args.seeds is not None else list(study.seeds)
    args.workdir.mkdir(parents=True, exist_ok=True)
    # PYTHONPATH: the recipes run the library next to this script (a worktree's own code).
    env = {**os.environ, "SDP_JOBS": str(args.jobs), "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "src")}
    if not args.report_only:
        if (warning := busy_warning(machine_load(), args.jobs)) is not None:
            print(f"[study] warning: {warning}", flush=True)
        export_policies(study, args.workdir)
    for grid in grids:
        if not args.report_only:
            command = grid_command(study, grid, seeds, extra)
            restored = restore(study, grid.grid, args.workdir)
            print(f"[study] {time.strftime('%H:%M:%S')} {study.name}/{grid.grid}: {restored} "
                  f"snapshots restored; {shlex.join(command)}", flush=True)
            code = run_grid(command, study, grid.grid, args.workdir, env)
            if code:
                print(f"[study] {grid.grid} failed ({code}); its finished runs are kept, "
                      "re-run to resume. Going on with the next grid.", flush=True)
        finished = snapshot(study, grid.grid, args.workdir)
        print(f"[study] {study.name}/{grid.grid}: {finished} finished runs", flush=True)
        if finished:
            report(study, grid)
    print(f"[study] {write_readme(study)}", flush=True)


if __name__ == "__main__":
    main()
