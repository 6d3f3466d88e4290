"""GPU check: the suite's CUDA tests (tiny SDP + PEBBLE, RUNE, SURF, MRN, Deep TAMER and SAC
runs on CUDA with every device asserted), then SAC updates/s at the paper's sizes on CUDA
against the CPU.

On a machine with a CUDA GPU and a CUDA build of torch (``make setup TORCH_SPEC=...``), run,
in a few minutes::

    python benchmarks/gpu_check.py
    python benchmarks/gpu_check.py --env-id dmc:quadruped-run --gpu-updates 1000

Where torch sees no GPU, the CUDA tests skip and only the CPU timing runs. No GPU result is
committed yet: ``results/speed/gpu_check.md`` is written by the first run on one. It checks:

1. **Placement, end to end** (``pytest -k cuda`` over the packages that place anything, in
   a subprocess; every selected test must pass and none may skip). Among them: a tiny
   trainer of each preference method through every phase on ``cuda``, with every
   parameter, buffer and optimiser state of the agent and the reward model and every field
   of the agent buffer asserted on the GPU, then resumed from a GPU checkpoint on the CPU
   and from a CPU one on the GPU (``tests/loop/test_trainer.py``); ``recipes/pebble.py
   device=cuda`` with the feedback store asserted on the CPU; ``recipes/sac.py`` on cuda
   resumed on the CPU; Deep TAMER taught by an oracle from the other device; the
   collectors running the agent's own actor rather than a copy
   (``tests/training/test_collect.py``).
2. **Speed.** SAC updates per second at the paper's sizes (2x1024 MLPs, batch 1024) on a
   replay buffer of random transitions of ``--env-id``, built on the device it is timed
   on: ``--gpu-updates`` on the GPU after a warm-up, ``--cpu-updates`` on the CPU (about
   5/s on the 2-core development machine). The GPU is synchronised before each clock read.

Writes ``results/speed/gpu_check.{json,md}`` with the command, the GPU's name and the numbers.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

import torch
from torchrl.envs.utils import RandomPolicy

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.data import make_agent_buffer
from sdp_torchrl.training import make_collector

ROOT = Path(__file__).resolve().parents[1]
# Where device placement is tested; -k cuda selects the CUDA cases (names and [cuda] ids).
CUDA_TESTS = ["tests/test_utils.py", "tests/agents", "tests/rewards", "tests/data",
              "tests/training", "tests/loop", "tests/recipes"]


def run_cuda_tests() -> dict:
    """The suite's CUDA tests in a subprocess (the suite's conftest pins one torch thread,
    which must not slow the CPU timing here); fails unless all pass and none skips."""
    command = [sys.executable, "-m", "pytest", "-q", "-rs", "-k", "cuda", "-p",
               "no:cacheprovider", *CUDA_TESTS]
    start = time.time()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""
    if done.returncode != 0 or "skipped" in summary:
        print(done.stdout[-20_000:], done.stderr[-5_000:], sep="\n")
        sys.exit(f"gpu_check: the CUDA tests did not all pass ({summary!r}).")
    return {"command": shlex.join(command[1:]), "summary": summary,
            "seconds": time.time() - start}


def sac_updates_per_s(env_id: str, device: str, updates: int, warmup: int,
                      rows: int = 5_000) -> float:
    """SAC updates/s at the paper's sizes on a buffer of ``rows`` random transitions."""
    cfg = sac_preset(env_id, "preference", "paper")
    env = make_env(env_id, seed=0)
    agent = SACAgent(cfg, env.observation_spec["observation"].shape[-1], env.action_spec,
                     device=device)
    buffer = make_agent_buffer(rows, cfg.batch_size, device=device)
    collector = make_collector(env, RandomPolicy(env.action_spec), frames_per_batch=1_000,
                               total_frames=rows, device=device)
    for batch in collector:
        buffer.extend(batch.reshape(-1))
    collector.shutdown()
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    for _ in range(warmup):
        agent.update(buffer.sample())
    sync()
    start = time.perf_counter()
    for _ in range(updates):
        agent.update(buffer.sample())
    sync()
    return updates / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="dmc:walker-walk")
    parser.add_argument("--gpu-updates", type=int, default=500)
    parser.add_argument("--cpu-updates", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--skip-tests", action="store_true", help="time only")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "gpu_check")
    args = parser.parse_args()
    if not torch.cuda.is_available():
        sys.exit("gpu_check needs a CUDA device; torch sees none "
                 f"(torch {torch.__version__}, CUDA build: {torch.version.cuda or 'none'}).")
    command = "python benchmarks/gpu_check.py " + shlex.join(sys.argv[1:])
    result = {"command": command, "date": time.strftime("%Y-%m-%d %H:%M"),
              "gpu": torch.cuda.get_device_name(0), "torch": torch.__version__,
              "cuda": torch.version.cuda, "env_id": args.env_id}
    if not args.skip_tests:
        result["cuda_tests"] = run_cuda_tests()
        print(f"[gpu_check] CUDA tests: {result['cuda_tests']['summary']}", flush=True)
    gpu = sac_updates_per_s(args.env_id, "cuda", args.gpu_updates, args.warmup)
    cpu = sac_updates_per_s(args.env_id, "cpu", args.cpu_updates, min(args.warmup, 2))
    result.update({"gpu_updates_per_s": gpu, "cpu_updates_per_s": cpu,
                   "cpu_threads": torch.get_num_threads(), "speedup": gpu / cpu})
    cfg = sac_preset(args.env_id, "preference", "paper")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    tests = result.get("cuda_tests", {}).get("summary", "not run (--skip-tests)")
    lines = [
        "# GPU check: device placement and SAC update rate", "",
        f"Command: `{command}` ({result['date']}), {result['gpu']}, torch {result['torch']} "
        f"(CUDA {result['cuda']}).", "",
        f"CUDA tests (`pytest -k cuda`): {tests}.", "",
        f"SAC updates/s, `{args.env_id}`, paper sizes ({len(cfg.hidden_sizes)}x"
        f"{cfg.hidden_sizes[0]}, batch {cfg.batch_size}):", "",
        "| device | updates/s |", "|---|---|",
        f"| cuda ({result['gpu']}) | {gpu:.1f} |",
        f"| cpu ({result['cpu_threads']} threads) | {cpu:.2f} |", "",
        f"Speed-up: **{gpu / cpu:.1f}x**."]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
