"""What a cartpole run's labels teach a reward model, refitted offline under other settings.

    python experiments/diagnostics/refit_reward.py runs/.../sdp+pebble/seed0
    python experiments/diagnostics/refit_reward.py RUN --variants sdp_stop sdp_all_epochs pebble_stop

A diagnostic of issue "The paper's effect, shown". It rebuilds the run's trainer from its
``config.yaml`` (same seed and code, so the same 50k random steps and, for SDP, the same
pre-trained model), then replays the run's feedback sessions on the run's own stored
labels, in order (session k trains on every label of sessions 1..k), under each variant:

- ``sdp_stop``: the run's SDP pre-training and its reward training (stop above 0.97
  accuracy): the run's own model again, a check that the replay is faithful;
- ``sdp_all_epochs``: the same, every session training its full ``max_epochs``;
- ``pebble_stop`` / ``pebble_all_epochs``: a randomly initialised model (the baseline's),
  the same labels, with and without the accuracy stop.

No agent is trained: the labels are fixed, so only the reward model's start and training
differ. ``--pair A.S B.T`` asks a counterfactual instead: label ``A`` of the run had shown
its segment ``S`` against segment ``T`` of label ``B`` (both segments the teacher was shown
in the run, ``B`` no later than ``A``'s session), labelled as the oracle labels (the larger
true return wins); every variant then also runs on those labels, as ``<variant> +pairs``.
Labels are indexed as in the store's training set. For example ``--pair 26.0 25.1`` puts
seed 1's held pole of label 26 against the 20 rad/s spinning of label 25, both from
session 4.

For each variant it gives r̂ of the hand-made states of
``probe_cartpole_reward.py`` (ensemble mean), the reward's scale over the run's 50k
random transitions (std of the ensemble-mean r̂), its Pearson correlation with the true
reward there, the epochs each session trained, and r̂ of the pole held upright / spun at
30 rad/s after each session. Writes
``results/archive/effect_bisection/refit_<arm>_seed<k>.md`` (``..._pairs.md`` with ``--pair``) with
the command.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import shlex
import sys
import tempfile
import time
from pathlib import Path

import torch
import yaml
from omegaconf import OmegaConf
from probe_cartpole_reward import STATES
from queried_segments import labels_by_session

from sdp_torchrl.agents import SACConfig, sac_preset
from sdp_torchrl.loop import FeedbackConfig, feedback_preset, fit_reward_model
from sdp_torchrl.methods import make_trainer
from sdp_torchrl.recipes import set_fields
from sdp_torchrl.training import RunLogger

ROOT = Path(__file__).resolve().parents[2]
VARIANTS = ("sdp_stop", "sdp_all_epochs", "pebble_stop", "pebble_all_epochs")


def _plain(config) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _config(run_dir: Path) -> tuple[dict, FeedbackConfig, SACConfig]:
    """The run's config and its cpu presets, checked equal to what the run resolved."""
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    fb = feedback_preset(cfg["env_id"], cfg["feedback"], sdp=bool(cfg["sdp"]), scale="cpu")
    sac = sac_preset(cfg["env_id"], cfg["feedback"], "cpu")
    # The run's command-line overrides (fb.queries.sampling=disagreement, ...), as the recipe
    # applies them.
    fb = fb.override(**set_fields(OmegaConf.create(cfg.get("fb") or {})))
    sac = sac.override(**set_fields(OmegaConf.create(cfg.get("sac") or {})))
    if _plain(fb) != cfg["resolved_feedback"] or _plain(sac) != cfg["resolved_sac"]:
        sys.exit(f"{run_dir} did not run the cpu presets of this code (with its overrides); refit it from a "
                 f"checkout of its code ({cfg.get('code_commit', cfg.get('code_version'))}).")
    return cfg, fb, sac


def _labels_by_session(run_dir: Path):
    """The run's labelled queries, and each one's session number."""
    if not (run_dir / "feedback" / "answers.jsonl").exists():  # the store would create one
        sys.exit(f"{run_dir} has no feedback store with answers (feedback/answers.jsonl).")
    labels, sessions = labels_by_session(run_dir)
    if not len(labels):
        sys.exit(f"{run_dir}/feedback holds no preference labels: nothing to refit.")
    return labels, sessions


PAIR = re.compile(r"^\d+\.[01]$")


def with_pairs(labels, sessions, pairs: list[tuple[str, str]]):
    """The labels with label ``A`` of each ``(A.S, B.T)`` replaced by segment ``S`` of ``A``
    against segment ``T`` of ``B``, labelled by the oracle (the larger true return wins).

    ``A`` and ``B`` index the store's training set (skipped queries left out). Segments are
    always read from the run's labels, so each is one the teacher was shown; ``B`` must
    come from ``A``'s session or an earlier one, which ``A``'s place in the replay keeps.
    """
    shown = labels
    labels = labels.clone()
    for first, second in pairs:
        if not (PAIR.match(first) and PAIR.match(second)):
            sys.exit(f"--pair {first} {second}: give LABEL.SEGMENT, e.g. 26.0 25.1.")
        (a, s), (b, t) = (map(int, spec.split(".")) for spec in (first, second))
        if not (a < len(shown) and b < len(shown)):
            sys.exit(f"--pair {first} {second}: the run has {len(shown)} labels (0-{len(shown) - 1}).")
        if sessions[b] > sessions[a]:
            sys.exit(f"--pair {first} {second}: label {b} comes from session {int(sessions[b])}, "
                     f"after label {a}'s session {int(sessions[a])}; it could not have been asked then.")
        seg_0, seg_1 = shown[a][f"segment_{s}"].clone(), shown[b][f"segment_{t}"].clone()
        labels["segment_0"][a], labels["segment_1"][a] = seg_0, seg_1  # in place, row a
        labels["label"][a] = float(seg_1["reward"].sum() > seg_0["reward"].sum())
    return labels, sessions


def refit(run_dir: Path, variant: str, tmp: Path, pairs: list[tuple[str, str]] = ()) -> dict:
    """One variant's replay: the final model's probe, scale, true correlation, epochs."""
    cfg, fb, sac = _config(run_dir)
    sdp = variant.startswith("sdp")
    fb = fb.override(sdp={"enabled": sdp})
    folder = tmp / (variant + ("_pairs" if pairs else ""))
    logger = RunLogger(folder, {}, wandb_mode="disabled")
    trainer = make_trainer(cfg.get("method", "pebble"), cfg["env_id"], sac, fb, folder,
                           logger, seed=int(cfg["seed"]), eval_every=10 ** 9, eval_episodes=1,
                           progress=False)
    trainer.collect_random()  # the run's random steps: same seed, same transitions
    trainer.standardize_reward_inputs()
    if sdp:
        trainer.pretrain_reward()
    else:
        from sdp_torchrl.sdp import start_feedback_phase

        start_feedback_phase(trainer.reward_model, fb.reward_model.feedback_activation)
    labels, sessions = _labels_by_session(run_dir)
    if pairs:
        labels, sessions = with_pairs(labels, sessions, pairs)
    rm = fb.reward_model
    stop = rm.stop_accuracy if variant.endswith("_stop") else None
    epochs, after = [], []
    for k in sorted(set(sessions.tolist())):
        metrics = fit_reward_model(trainer.reward_loss, trainer.reward_optim,
                                   labels[sessions <= k], max_epochs=rm.max_epochs,
                                   batch_size=rm.batch_size, stop_accuracy=stop,
                                   generator=trainer.generator, device=trainer.device)
        epochs.append(int(metrics.get("reward_model/epochs", metrics.get("epochs", 0))))
        with torch.no_grad():  # what the agent is paid for until the next session
            still, spun = trainer.reward_model.member_rewards(
                torch.tensor([STATES["upright, still"], STATES["upright, spinning 30 rad/s"]]),
                torch.zeros(2, 1)).mean(-1).tolist()
        after.append(f"{still:+.2f}/{spun:+.2f}")
    rows = trainer.buffer.rows()
    obs, act = rows["observation"], rows["action"]
    with torch.no_grad():
        learned = trainer.reward_model.member_rewards(obs, act).mean(-1)
        states = torch.tensor(list(STATES.values()))
        probe = trainer.reward_model.member_rewards(states, torch.zeros(len(states), 1)).mean(-1)
    true = rows["next", "reward"].reshape(-1)
    corr = torch.corrcoef(torch.stack([learned.reshape(-1), true]))[0, 1]
    logger.close()
    return {"probe": dict(zip(STATES, probe.tolist(), strict=True)),
            "scale": float(learned.std()), "true_corr": float(corr), "epochs": epochs,
            "after_each_session": after}


def report(run_dir: Path, results: dict[str, dict], command: str) -> str:
    names = list(STATES)
    lines = [f"# Refitting `{run_dir}`'s reward offline", "",
             f"Command: `{command}` ({time.strftime('%Y-%m-%d %H:%M')}). The run's labels, "
             "sessions replayed in order; r̂ is the ensemble mean (action 0); scale and "
             "correlation over the run's 50k random transitions.", "",
             "| variant | " + " | ".join(names) + " | scale (std) | corr. with true | "
             "epochs per session | r̂ upright still / spinning 30 rad/s after each session |",
             "|---|" + "---|" * (len(names) + 4)]
    for variant, r in results.items():
        lines.append(f"| {variant} | " + " | ".join(f"{r['probe'][n]:+.3f}" for n in names)
                     + f" | {r['scale']:.3f} | {r['true_corr']:+.2f} | "
                     + " ".join(map(str, r["epochs"])) + " | "
                     + " ".join(r["after_each_session"]) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a finished cartpole preference run")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--pair", nargs=2, action="append", default=[], metavar=("A.S", "B.T"),
                        help="replace label A by its segment S against label B's segment T "
                             "(oracle-labelled); repeatable")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {}
    pairs = [tuple(p) for p in args.pair]
    if not (args.run_dir / "config.yaml").exists():
        parser.error(f"{args.run_dir} has no config.yaml: give a finished run's folder")
    if pairs:  # checked before minutes of random steps and pre-training
        with_pairs(*_labels_by_session(args.run_dir), pairs)
    with tempfile.TemporaryDirectory() as tmp:
        for variant in args.variants:
            results[variant] = refit(args.run_dir, variant, Path(tmp))
            print(f"[refit] {variant}: {results[variant]}", flush=True)
            if pairs:
                name = f"{variant} +pairs " + ", ".join(f"{a}-{b}" for a, b in pairs)
                results[name] = refit(args.run_dir, variant, Path(tmp), pairs)
                print(f"[refit] {name}: {results[name]}", flush=True)
    cfg = yaml.safe_load((args.run_dir / "config.yaml").read_text())
    arm = ("sdp+" if cfg.get("sdp") else "") + cfg.get("method", "pebble")
    suffix = "_pairs" if pairs else ""  # never overwrite a plain refit's report
    out = args.out or ROOT / "results" / "archive" / "effect_bisection" / f"refit_{arm}_seed{cfg['seed']}{suffix}.md"
    command = "python experiments/diagnostics/refit_reward.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    text = report(args.run_dir, results, command)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
