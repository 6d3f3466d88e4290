"""Feedback efficiency: X vs SDP + X at a fixed label budget, several seeds, cpu preset.

    python benchmarks/feedback_efficiency.py --feedback preference --seeds 0 1 2 3 4 --jobs 2
    python benchmarks/feedback_efficiency.py --feedback scalar --env-id dmc:walker-walk
    python benchmarks/feedback_efficiency.py --method rune --seeds 0 1 2 3 4 --jobs 2
    python benchmarks/feedback_efficiency.py --feedback scalar --budget 100 --baseline deep_tamer \\
        --baseline-args +method_args.teacher_checkpoint=results/teachers/sac_oracle_cartpole-swingup_seed0

The Deep TAMER teacher above is committed (``results/teachers/README.md``); the committed
Deep TAMER results were made with the same file at ``runs/benchmarks/sac_oracle/...``.

Each run is ``recipes/pebble.py`` in its own process (one torch thread). A finished run's
curve goes to ``results/feedback_efficiency/<name>/<method>_seed<k>.json`` at once (commit it
yourself: ``git add results/feedback_efficiency && git commit``); re-running skips finished runs, so the benchmark can be
stopped and resumed. The report (``results/feedback_efficiency/<name>.md`` and ``.png``)
uses the library's own statistics (``sdp_torchrl.analysis``): final return and AUC as
mean ± 1.96·std(ddof=0)/√n, and Welch's one-sided test (SDP + X > X), as the paper's tables;
the two-sided p-value is given too. ``--summary`` puts every table's row in one file,
``results/feedback_efficiency/README.md``.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from sdp_torchrl.analysis import (
    RunRecord,
    auc,
    ci95,
    final_score,
    headline_bars,
    learning_auc,
    paper_final,
    plot_curves,
    score_at,
    welch_test,
)
from sdp_torchrl.recipes import slug
from sdp_torchrl.training import read_metrics

ROOT = Path(__file__).resolve().parents[1]

# The cpu preset's schedule: 50k random steps (the paper's sub-optimal data), then the
# preset's exploration and learning steps (fb.schedule.learning_steps: 100k, cartpole 200k),
# feedback every 5% of the learning window (cartpole 10000).
SCHEDULES = {
    "learning": ["scale=cpu", "eval_every=10000", "eval_episodes=5"],
    # Cartpole's 200k window with the 100k window's feedback every 5000: the 48 labels
    # spent by 30k learning steps (results/effect_bisection.md, "The learning window").
    "learning_freq5000": ["scale=cpu", "fb.schedule.feedback_frequency=5000",
                          "eval_every=10000", "eval_episodes=5"],
    # The cpu preset before cartpole's window grew to 200k learning steps: every run of its
    # cartpole table is still on the swing-up plateau at its end.
    "learning_100k": ["scale=cpu", "fb.schedule.learning_steps=100000", "eval_every=10000",
                      "eval_episodes=5"],
    # The short schedule of the first tables: 80k steps in all, of which 50k random and
    # 2k exploration, feedback every 4000, the old SAC preset (batch 128, an update after
    # every step, target every 2nd update, tanh-bounded log-std, leaky-ReLU output). Every
    # arm, the SAC oracle included, is still on the swing-up plateau at its end.
    "short": ["scale=cpu", "total_steps=80000", "fb.schedule.feedback_frequency=4000",
              "sac.batch_size=128", "sac.frames_per_batch=1", "sac.target_update_freq=2",
              "sac.actor_scale=bounded_tanh", "eval_every=10000", "eval_episodes=5"],
}
# The old cartpole preference preset, which the short schedule's tables ran: exploration
# and a leaky-ReLU output after pre-training (the cpu preset now has neither).
SHORT_CARTPOLE_PREFERENCE = ["fb.schedule.unsup_steps=2000",
                             "fb.reward_model.feedback_activation=leaky_relu"]


def _schedule(args) -> list[str]:
    """The schedule's overrides for this table's env and feedback."""
    extra = (SHORT_CARTPOLE_PREFERENCE if args.schedule == "short" and args.feedback ==
             "preference" and args.env_id == "dmc:cartpole-swingup" else [])
    return [*SCHEDULES[args.schedule], *extra]


TAMER_SEGMENT = 50  # DeepTAMERConfig.segment_size: per-step labels per segment of budget


def _name(args) -> str:
    name = f"{args.feedback}_{slug(args.env_id.split(':', 1)[1])}_budget{args.budget}"
    if args.method != "pebble":
        name += f"_{args.method}"
    if args.baseline:
        name += f"_vs_{args.baseline}"
    return name


def _label(method: str, feedback: str, sdp: bool) -> str:
    """File-name label of one arm: ``pebble``, ``sdp+r-pebble``, ``rune``, ``deep-tamer``."""
    base = "r-pebble" if (method, feedback) == ("pebble", "scalar") else method.replace("_", "-")
    return f"sdp+{base}" if sdp else base


def _arms(args) -> list[tuple[str, bool, list[str]]]:
    """(method, sdp, extra overrides) of the baseline arm, then of the SDP arm."""
    baseline = args.baseline or args.method
    return [(baseline, False, list(args.baseline_args)), (args.method, True, [])]


def _method(args, sdp: bool) -> str:
    method, arm_sdp, _ = _arms(args)[int(sdp)]
    return _label(method, args.feedback, arm_sdp)


def _launch(args, results: Path) -> None:
    pending = []
    for seed in args.seeds:
        for arm, (method, sdp, extra) in enumerate(_arms(args)):
            out = results / f"{_method(args, bool(arm))}_seed{seed}.json"
            if out.exists():
                continue
            runs = args.runs if args.schedule == "short" else args.runs / args.schedule
            run_dir = runs / _name(args) / _method(args, bool(arm)) / f"seed{seed}"
            # Deep TAMER's labels are per state-action: a budget of segments is 50x as many.
            budget = args.budget * (TAMER_SEGMENT if method == "deep_tamer" else 1)
            cmd = [sys.executable, str(ROOT / "recipes" / "pebble.py"), f"env_id={args.env_id}",
                   f"seed={seed}", f"method={method}", f"feedback={args.feedback}",
                   f"sdp={str(sdp).lower()}", f"fb.queries.budget={budget}", "threads=1",
                   "progress=false", "wandb.mode=disabled", f"run_dir={run_dir}",
                   *_schedule(args), *args.overrides, *extra]
            pending.append((out, run_dir, cmd))
    if args.collect_only:
        for out, run_dir, _ in pending:
            if (run_dir / "summary.json").exists():
                _write_seed(out, run_dir)
            else:
                print(f"not finished, left out: {run_dir}", flush=True)
        return
    running = []
    while pending or running:
        while pending and len(running) < args.jobs:
            out, run_dir, cmd = pending.pop(0)
            run_dir.mkdir(parents=True, exist_ok=True)
            log = open(run_dir / "stdout.log", "a")
            print(f"start: {shlex.join(cmd)}", flush=True)
            running.append((out, run_dir, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)))
        out, run_dir, proc = running.pop(0)
        if proc.wait() != 0:
            print(f"FAILED ({proc.returncode}): see {run_dir / 'stdout.log'}", flush=True)
            continue
        _write_seed(out, run_dir)


def _write_seed(out: Path, run_dir: Path) -> None:
    """The per-seed result file of one finished run folder."""
    steps, scores = read_metrics(run_dir)["eval/score"]
    summary = json.loads((run_dir / "summary.json").read_text())
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    fb = config["resolved_feedback"]
    schedule = fb.get("schedule", fb)  # runs written before FeedbackConfig's groups: flat
    out.write_text(json.dumps({"steps": steps.tolist(), "scores": scores.tolist(),
                               "final": final_score(scores), "auc": auc(scores),
                               "learning_start": schedule["random_steps"]
                               + schedule["unsup_steps"],
                               "labels": summary["labels"],
                               "wall_time_s": summary["wall_time_s"],
                               "code": config.get("code_version")}, indent=2))
    print(f"done: {out.name} final {final_score(scores):.1f}", flush=True)


RANDOM_STEPS = 50_000  # the presets' random steps (the sub-optimal data)


def _start(run: dict) -> int:
    """Where a run's learning window starts: after its random steps and exploration (runs
    recorded before the field was kept had 50k random steps)."""
    return int(run.get("learning_start", RANDOM_STEPS))


def _learning_auc(runs: list[dict]) -> list[float]:
    return [learning_auc(r["steps"], r["scores"], _start(r)) for r in runs]


def _score_at(runs: list[dict], learning_steps: int) -> list[float]:
    """Each run's first evaluation at or after ``learning_steps`` learning steps (the
    evaluations lie on multiples of eval_every, the learning window may start between
    them); runs that end before are left out."""
    values = []
    for r in runs:
        at = [s for s in r["steps"] if s >= _start(r) + learning_steps]
        if at:
            values.append(score_at(r["steps"], r["scores"], at[0]))
    return values


def _report(args, results: Path, command: str) -> None:
    runs = {m: [json.loads(p.read_text()) for p in sorted(results.glob(f"{m}_seed*.json"))]
            for m in (_method(args, False), _method(args, True))}
    base, sdp = runs.values()
    lines = [f"# Feedback efficiency: {_method(args, False)} vs {_method(args, True)}, "
             f"`{args.env_id}`, {args.budget} labels", "",
             f"Command: `{command}`", "",
             f"Schedule ({args.schedule}): " + " ".join(_schedule(args)) + " (see recipes/configs/pebble.yaml "
             "and the presets' notes). Scores are true returns, 5 deterministic episodes per "
             "evaluation.", "",
             "| method | seeds | final return | AUC |", "|---|---|---|---|"]
    for method, rs in runs.items():
        if not rs:
            lines.append(f"| {method} | 0 | - | - |")
            continue
        finals, aucs = [r["final"] for r in rs], [r["auc"] for r in rs]
        lines.append(f"| {method} | {len(rs)} | {np.mean(finals):.1f} ± {ci95(finals):.1f} | "
                     f"{np.mean(aucs):.0f} ± {ci95(aucs):.0f} |")
    if len(base) >= 2 and len(sdp) >= 2:
        for what in ("final", "auc"):
            a, b = [r[what] for r in sdp], [r[what] for r in base]
            lines.append("")
            lines.append(f"{what}: Welch one-sided p (SDP > base) = {welch_test(a, b):.3f}; "
                         f"two-sided p = {welch_test(a, b, 'two-sided'):.3f}")
        # Not the paper's AUC: the evaluations during the random steps are the same for
        # both arms of a seed (the actor has not been trained), so they only add noise.
        a, b = _learning_auc(sdp), _learning_auc(base)
        lines += ["", f"Secondary, not a paper statistic: AUC over the learning window (the "
                  f"evaluations after the random steps and the exploration): {np.mean(b):.0f} ± {ci95(b):.0f} (base) vs "
                  f"{np.mean(a):.0f} ± {ci95(a):.0f} (SDP); Welch one-sided p = "
                  f"{welch_test(a, b):.3f}, two-sided p = {welch_test(a, b, 'two-sided'):.3f}."]
        lines += ["", "Score at equal learning steps (env steps after the random steps and the "
                  "exploration), mean ± 95% interval over seeds:", "",
                  "| learning steps | base | SDP | Welch one-sided p |", "|---|---|---|---|"]
        last = max(max(r["steps"]) - _start(r) for r in base + sdp)
        for step in range(20_000, last + 1, 20_000):
            a, b = _score_at(sdp, step), _score_at(base, step)
            if len(a) >= 2 and len(b) >= 2:
                lines.append(f"| {step:,} | {np.mean(b):.1f} ± {ci95(b):.1f} | "
                             f"{np.mean(a):.1f} ± {ci95(a):.1f} | {welch_test(a, b):.3f} |")
    else:
        lines += ["", "Too few finished seeds for a test yet."]
    lines += ["", "Per seed:", "", "| method | seed file | final | AUC | labels | wall (min) |",
              "|---|---|---|---|---|---|"]
    for method in runs:
        for p in sorted(results.glob(f"{method}_seed*.json")):
            r = json.loads(p.read_text())
            lines.append(f"| {method} | {p.name} | {r['final']:.1f} | {r['auc']:.0f} | "
                         f"{r['labels']} | {r['wall_time_s'] / 60:.1f} |")
    report = results.parent / f"{_name(args)}.md"
    report.write_text("\n".join(lines) + "\n")
    records = [RunRecord(run_dir=results, env_id=args.env_id, method=method,
                         feedback=args.feedback, sdp=sdp, seed=i,
                         steps=np.array(r["steps"]), scores=np.array(r["scores"]),
                         finished=True)
               for (method, sdp, _), rs in zip(_arms(args), runs.values(), strict=True)
               for i, r in enumerate(rs)]
    plot_curves(records, args.env_id, [(m, args.feedback, sdp) for m, sdp, _ in _arms(args)],
                report.with_suffix(".png"), title=f"{args.env_id}, {args.budget} labels, cpu preset")
    print(report.read_text())


def summary(root: Path) -> str:
    """One row per finished table under ``root``: base vs SDP arm, final and AUC, Welch p.

    A table is a folder of ``<arm>_seed<k>.json`` files with two arms, the one whose label
    starts with ``sdp+`` being the treatment. Writes ``root/README.md`` and returns its text.
    """
    lines = ["# Feedback efficiency: every table", "",
             "Written by `python benchmarks/feedback_efficiency.py --summary` from the per-seed "
             "files; each table's own report (`<table>.md`, with its command) and curves "
             "(`<table>.png`) lie beside its folder. mean ± 1.96·std(ddof=0)/√n; p is Welch's "
             "test, one-sided (SDP arm > base arm).", "",
             "| table | base arm | SDP arm | n | final, base | final, SDP | p (final) | "
             "AUC, base | AUC, SDP | p (AUC) |", "|---|---|---|---|---|---|---|---|---|---|"]
    bars = []
    for folder in sorted(d for d in root.iterdir() if d.is_dir()):
        arms: dict[str, list[dict]] = {}
        for path in sorted(folder.glob("*_seed*.json")):
            arms.setdefault(path.name.rsplit("_seed", 1)[0], []).append(json.loads(path.read_text()))
        treated = [a for a in arms if a.startswith("sdp+")]
        if len(arms) != 2 or len(treated) != 1:
            continue
        (sdp,), (base,) = treated, [a for a in arms if a != treated[0]]
        row = [f"[{folder.name}]({folder.name}.md)", base, sdp,
               f"{len(arms[base])} / {len(arms[sdp])}"]
        for what in ("final", "auc"):
            a, b = [r[what] for r in arms[sdp]], [r[what] for r in arms[base]]
            row += [f"{np.mean(b):.1f} ± {ci95(b):.1f}", f"{np.mean(a):.1f} ± {ci95(a):.1f}",
                    f"{welch_test(a, b):.3f}" if min(len(a), len(b)) >= 2 else "-"]
        lines.append("| " + " | ".join(row) + " |")
        base_final, sdp_final = [r["final"] for r in arms[base]], [r["final"] for r in arms[sdp]]
        name = re.match(r"(preference|scalar)_(.+)_budget(\d+)", folder.name)
        bars.append({
            "label": f"{base} vs {sdp}\n{name.group(2) if name else folder.name}",
            "ours": (np.mean(base_final), ci95(base_final), len(base_final),
                     np.mean(sdp_final), ci95(sdp_final), len(sdp_final)),
            "paper": name and paper_final(name.group(2), name.group(1), base, int(name.group(3)))})
    if bars:
        headline_bars(bars, root / "summary.png",
                      title="Final return: ours (cpu preset) beside the paper's")
        lines += ["", "![final returns beside the paper's](summary.png)", "",
                  "`summary.png`: each table's final return, ours beside the paper's where the "
                  "paper has the row (pale bars), mean with its 95% interval; our n (base / SDP) "
                  "under each group."]
    text = "\n".join(lines) + "\n"
    (root / "README.md").write_text(text)
    return text


def _results_root(args) -> Path:
    root = ROOT / "results" / "feedback_efficiency"
    return root / {"short": "short_schedule", "learning": ""}.get(args.schedule, args.schedule)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--feedback", choices=["preference", "scalar"], default="preference")
    parser.add_argument("--budget", type=int, default=48)
    parser.add_argument("--method", default="pebble",
                        help="the method run with and without SDP (sdp_torchrl.methods)")
    parser.add_argument("--baseline", default=None,
                        help="compare SDP + --method against this method instead (e.g. "
                             "deep_tamer against SDP + R-PEBBLE)")
    parser.add_argument("--baseline-args", nargs="*", default=[],
                        help="Hydra overrides for the baseline arm only")
    parser.add_argument("--schedule", choices=sorted(SCHEDULES), default="learning",
                        help="learning: the cpu preset (100k learning steps, cartpole 200k; "
                             "the default); learning_freq5000: cartpole's 200k window with "
                             "feedback every 5000; learning_100k: the preset before cartpole's "
                             "window grew; short: the first tables' 80k-step schedule. Other schedules "
                             "than learning write under results/feedback_efficiency/<schedule>/ "
                             "(short: short_schedule/)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "benchmarks" / "feedback_efficiency")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--collect-only", action="store_true",
                        help="write the result files of the finished run folders, launch nothing")
    parser.add_argument("--summary", action="store_true",
                        help="only write results/feedback_efficiency/README.md: every table in one")
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides for the recipe")
    args = parser.parse_args()
    if args.summary:
        print(summary(_results_root(args)))
        return
    results = _results_root(args) / _name(args)
    results.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/feedback_efficiency.py " + shlex.join(
        [a for a in sys.argv[1:] if a not in ("--report-only", "--collect-only")])
    if not args.report_only:
        _launch(args, results)
    _report(args, results, command)


if __name__ == "__main__":
    main()
