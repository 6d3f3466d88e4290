"""What the learned-reward label adds to one env step, on either kernel path of the model.

    python benchmarks/env_step_label.py                   # cartpole, 3 x 3000 steps each way

Every collected step of a feedback run passes through the trainer's env stack, which ends
in :class:`~sdp_torchrl.rewards.LearnedReward`: one row through the reward ensemble (the
cpu preset's 3 members of 4x128). CPU inference over many rows runs one GEMM per member
and layer (faster there, ``results/speed/relabel.md``); one row runs the batched kernels. This
script times random-action rollouts through the env stack without the label (the floor),
with it (one row: the batched kernels), and with the label forced onto the per-member
GEMMs, and with the label deferred to the collected rollout (``per_step=False``, then one
call on the whole batch, as the trainer's collectors do), alternating in one process, and
writes ``<out>.md`` and ``<out>.json``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import time
from pathlib import Path

import torch

from sdp_torchrl import make_env
from sdp_torchrl.loop import RewardModelConfig
from sdp_torchrl.rewards import LearnedReward, RewardEnsemble

ROOT = Path(__file__).resolve().parents[1]


def rollout_rate(env, steps: int, postproc=None) -> float:
    """Env steps per second of a random-action rollout of ``steps`` steps, ``postproc``
    (if any) applied to the whole rollout inside the timing."""
    start = time.perf_counter()
    rollout = env.rollout(steps, break_when_any_done=False)
    if postproc is not None:
        postproc(rollout)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "env_step_label")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    cfg = RewardModelConfig()
    bare = make_env(args.env_id, seed=0)
    labelled = make_env(args.env_id, seed=0)
    obs_dim = bare.observation_spec["observation"].shape[-1]
    model = RewardEnsemble(obs_dim, bare.action_spec.shape[-1], num_members=cfg.num_members,
                           hidden_sizes=cfg.hidden_sizes)
    labelled.append_transform(LearnedReward(model))
    deferred_env = make_env(args.env_id, seed=0)
    deferred_label = LearnedReward(model, per_step=False)
    deferred_env.append_transform(deferred_label)

    per_member_chain = model._per_member_chain
    width = obs_dim + bare.action_spec.shape[-1]

    def forced_per_member(observation, action):
        return per_member_chain(torch.cat([observation, action], -1).reshape(-1, width)).squeeze(-1)

    default, forced = "label (one row: batched kernels)", "label forced onto per-member GEMMs"
    deferred = "label deferred to the collected batch (per_step=False)"
    rates = {"no label": [], default: [], forced: [], deferred: []}
    for _ in range(args.repeats):
        rates["no label"].append(rollout_rate(bare, args.steps))
        rates[default].append(rollout_rate(labelled, args.steps))
        model.member_rewards_first = forced_per_member
        rates[forced].append(rollout_rate(labelled, args.steps))
        del model.member_rewards_first  # back to the class's method
        rates[deferred].append(rollout_rate(deferred_env, args.steps, deferred_label))
    median = {k: statistics.median(v) for k, v in rates.items()}
    per_step_ms = {k: 1e3 / v for k, v in median.items()}
    label_ms = {k: per_step_ms[k] - per_step_ms["no label"] for k in per_step_ms if k != "no label"}

    command = "python benchmarks/env_step_label.py " + shlex.join(sys.argv[1:])
    lines = ["# The learned-reward label of one env step", "",
             f"Command: `{command.strip()}` ({time.strftime('%Y-%m-%d %H:%M')}, torch "
             f"{torch.__version__}, {args.threads} thread(s)). `{args.env_id}` random-action "
             f"rollouts of {args.steps} steps through `make_env`'s stack, medians of "
             f"{args.repeats} alternating repeats; model {cfg.num_members} x "
             f"{list(cfg.hidden_sizes)}.", "",
             "| env stack | steps/s | ms per step | of which the label |", "|---|---|---|---|"]
    for key, rate in median.items():
        label = f"{label_ms[key]:.2f}" if key in label_ms else "-"
        lines.append(f"| {key} | {rate:.0f} | {per_step_ms[key]:.2f} | {label} |")
    lines += ["", f"The label is {label_ms[default] / per_step_ms[default]:.0%} of a labelled "
              f"env step; forced onto the per-member GEMMs it costs "
              f"{label_ms[forced] / label_ms[default]:.2f}x as much; deferred to the "
              f"{args.steps}-step batch, {label_ms[deferred] / label_ms[default]:.2f}x as much "
              "(the trainer's way since the label moved into its collectors' postproc)."]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(
        {"command": command, "rates": rates, "median": median, "label_ms": label_ms}, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
