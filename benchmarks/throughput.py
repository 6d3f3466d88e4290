"""Throughput of the SAC recipe against a bare loop of the same TorchRL pieces.

Both run the same env, ``Collector``, agent buffer and ``SACAgent`` at the same sizes
(``cpu`` preset, one gradient step per env step); the recipe adds its logging, progress bar,
timers and schedule checks. Runs alternate (bare, recipe, bare, recipe, ...) in one process
so both see the same machine state; each reports env steps/s over the training loop,
updates included, evaluation and checkpointing excluded. Writes
``results/throughput_sac.{md,json}``.

    python benchmarks/throughput.py --steps 3000 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch
from torchrl.collectors import Collector

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.data import make_agent_buffer
from sdp_torchrl.recipes import compose_config, register_resolvers, run_sac

ROOT = Path(__file__).resolve().parents[1]
register_resolvers()


def bare_loop(env_id: str, steps: int, random_steps: int, seed: int) -> float:
    """The same pieces as the recipe, with nothing else: env steps/s over the loop."""
    torch.manual_seed(seed)
    cfg = sac_preset(env_id, "preference", "cpu")
    env = make_env(env_id, seed=seed)
    agent = SACAgent(cfg, env.observation_spec["observation"].shape[-1], env.action_spec)
    buffer = make_agent_buffer(steps, cfg.batch_size)
    collector = Collector(env, agent.actor, frames_per_batch=1, total_frames=steps,
                          init_random_frames=random_steps)
    done = 0
    start = time.time()
    for batch in collector:
        buffer.extend(batch.reshape(-1).exclude("loc", "scale"))
        done += batch.numel()
        if done > random_steps:
            agent.update(buffer.sample())
    elapsed = time.time() - start
    collector.shutdown()
    return steps / elapsed


def recipe_loop(env_id: str, steps: int, random_steps: int, seed: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose_config(ROOT / "recipes" / "configs", "sac", [
            f"env_id={env_id}", f"seed={seed}", "scale=cpu", f"total_steps={steps}",
            f"random_steps={random_steps}", f"eval_every={10 * steps}", "eval_episodes=1",
            f"checkpoint_every={10 * steps}", f"run_dir={tmp}", "wandb.mode=disabled"])
        return run_sac(cfg)["train_env_steps_per_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--random-steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "throughput_sac")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    command = "python benchmarks/throughput.py " + shlex.join(sys.argv[1:])
    bare, recipe = [], []
    for rep in range(args.repeats):
        bare.append(bare_loop(args.env_id, args.steps, args.random_steps, rep))
        recipe.append(recipe_loop(args.env_id, args.steps, args.random_steps, rep))
        print(f"repeat {rep}: bare {bare[-1]:.1f} steps/s, recipe {recipe[-1]:.1f} steps/s", flush=True)
    ratio = statistics.median(recipe) / statistics.median(bare)
    paired = [r / b for r, b in zip(recipe, bare, strict=False)]
    cfg = sac_preset(args.env_id, "preference", "cpu")
    result = {"command": command, "env_id": args.env_id, "steps": args.steps,
              "random_steps": args.random_steps, "threads": args.threads,
              "sizes": {"hidden": cfg.hidden_sizes, "batch": cfg.batch_size},
              "bare_steps_per_s": bare, "recipe_steps_per_s": recipe,
              "median_ratio": ratio, "paired_ratios": paired,
              "date": time.strftime("%Y-%m-%d %H:%M")}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    lines = [
        "# SAC recipe throughput vs a bare loop of the same TorchRL pieces", "",
        f"Command: `{command}` ({result['date']}, {args.threads} torch thread(s), 2-core machine).",
        "", f"`{args.env_id}`, cpu preset ({len(cfg.hidden_sizes)}x{cfg.hidden_sizes[0]}, batch "
        f"{cfg.batch_size}), {args.steps} env steps of which {args.random_steps} random, one "
        "gradient step per env step after them. Env steps/s over the training loop, "
        "updates included, evaluation and checkpointing excluded.", "",
        "| repeat | bare loop (steps/s) | recipe (steps/s) | recipe / bare |", "|---|---|---|---|"]
    for i, (b, r) in enumerate(zip(bare, recipe, strict=False)):
        lines.append(f"| {i} | {b:.1f} | {r:.1f} | {r / b:.1%} |")
    lines += ["", f"Median recipe / median bare: **{ratio:.1%}** (target >= 90%)."]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
