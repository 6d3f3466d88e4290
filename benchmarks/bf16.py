"""bfloat16 autocast against float32: the SAC update and the reward model, same process.

    python benchmarks/bf16.py --updates 200 --repeats 5

Three pairs, each timed alternately (fp32, bf16, fp32, bf16, ...) on one torch thread so both
sides see the same machine state, ``--repeats`` times ``--updates`` steps each:

1. ``SACAgent.update`` (cpu preset: 2x256, batch 256) with and without ``autocast_bf16``;
2. a reward-model step: the Bradley-Terry loss of the 3x(4x128) ensemble on 128 pairs of
   50-step segments, backward and Adam step, with the forward under autocast or not;
3. relabelling: the ensemble's mean reward of 8192 transitions (``relabel_buffer_``'s chunk),
   no gradient.

Writes ``results/speed/bf16.{md,json}``: each pair's median ratio (fp32 time / bf16 time; above
1 means bf16 is faster) with min and max over the repeats, and the command. The library
offers bf16 for a part only where it is at least 1.3x faster and its learning curves agree
with fp32's within their seed spread; the report says which parts pass the speed bar.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shlex
import statistics
import sys
import time
from pathlib import Path

import torch

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.rewards import BradleyTerryLoss, RewardEnsemble

ROOT = Path(__file__).resolve().parents[1]
BAR = 1.3  # the speed-up a part needs before bf16 is offered for it


def _autocast(on: bool):
    return torch.autocast("cpu", dtype=torch.bfloat16) if on else contextlib.nullcontext()


def _timed(step, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        step()
    return time.perf_counter() - start


def sac_steps(seed: int = 0):
    """(fp32 step, bf16 step) of two identical agents on the same pre-drawn batches."""
    env = make_env("dmc:cartpole-swingup", seed=seed)
    cfg = sac_preset("dmc:cartpole-swingup", "preference", "cpu")
    torch.manual_seed(seed)
    with torch.no_grad():
        data = env.rollout(2000, break_when_any_done=False).reshape(-1)
    batches = [data[torch.randint(len(data), (cfg.batch_size,))] for _ in range(16)]
    agents = {on: SACAgent(cfg, data["observation"].shape[-1], env.action_spec,
                           autocast_bf16=on) for on in (False, True)}
    counters = {False: 0, True: 0}

    def step(on):
        def run():
            agents[on].update(batches[counters[on] % len(batches)])
            counters[on] += 1
        return run
    return step(False), step(True)


def reward_steps(seed: int = 0):
    """(fp32 step, bf16 step) of a Bradley-Terry update of the ensemble."""
    torch.manual_seed(seed)
    obs_dim, act_dim, pairs, length = 5, 1, 128, 50
    models = {on: RewardEnsemble(obs_dim, act_dim) for on in (False, True)}
    losses = {on: BradleyTerryLoss(models[on]) for on in (False, True)}
    optims = {on: torch.optim.Adam(models[on].parameters(), lr=3e-4) for on in (False, True)}
    from tensordict import TensorDict

    def segment():
        return TensorDict({"observation": torch.randn(pairs, length, obs_dim),
                           "action": torch.rand(pairs, length, act_dim) * 2 - 1}, [pairs, length])

    batch = TensorDict({"segment_0": segment(), "segment_1": segment(),
                        "label": (torch.rand(pairs) > 0.5).float(),
                        "mask": torch.ones(pairs, dtype=torch.bool)}, [pairs])

    def step(on):
        def run():
            with _autocast(on):
                out = losses[on](batch)
            loss = sum(v for k, v in out.items() if k.startswith("loss_"))
            optims[on].zero_grad(set_to_none=True)
            loss.float().backward()
            optims[on].step()
        return run
    return step(False), step(True)


def relabel_steps(seed: int = 0):
    """(fp32 step, bf16 step) of the ensemble's mean reward on one relabelling chunk."""
    torch.manual_seed(seed)
    model = RewardEnsemble(5, 1)
    obs, act = torch.randn(8192, 5), torch.rand(8192, 1) * 2 - 1

    def step(on):
        def run():
            with torch.no_grad(), _autocast(on):
                model.member_rewards(obs, act).mean(0)
        return run
    return step(False), step(True)


def cpu_bf16_flags() -> str:
    """The CPU's model and its bfloat16 instructions, from /proc/cpuinfo (Linux): without
    AVX-512 BF16 or AMX, bf16 matmuls are emulated."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return "unknown CPU"
    model = next((line.split(":", 1)[1].strip() for line in info.splitlines()
                  if line.startswith("model name")), "unknown CPU")
    flags = set(next((line.split(":", 1)[1].split() for line in info.splitlines()
                      if line.startswith("flags")), []))
    have = sorted(flags & {"avx512_bf16", "amx_bf16", "avx512f", "avx2"})
    return f"{model}; flags: {', '.join(have) or 'none of avx2, avx512f, avx512_bf16, amx_bf16'}"


def measure(pair, n: int, repeats: int) -> dict:
    fp32, bf16 = pair
    fp32(), bf16()  # warm-up: lazy initialisation, allocator, oneDNN kernels
    ratios, times = [], {"fp32": [], "bf16": []}
    for _ in range(repeats):
        a = _timed(fp32, n)
        b = _timed(bf16, n)
        times["fp32"].append(a)
        times["bf16"].append(b)
        ratios.append(a / b)
    return {"ratios": ratios, "median": statistics.median(ratios), "min": min(ratios),
            "max": max(ratios), "fp32_ms": 1e3 * statistics.median(times["fp32"]) / n,
            "bf16_ms": 1e3 * statistics.median(times["bf16"]) / n}


PARTS = {"sac_update": sac_steps, "reward_step": reward_steps, "relabel_chunk": relabel_steps}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--parts", nargs="+", choices=list(PARTS), default=list(PARTS))
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "bf16")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    command = "python benchmarks/bf16.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    cpu_bf16 = torch.backends.mkldnn.is_available()
    results = {}
    for name in args.parts:
        results[name] = measure(PARTS[name](), args.updates, args.repeats)
        r = results[name]
        print(f"{name}: fp32 / bf16 {r['median']:.2f}x (min {r['min']:.2f}, max "
              f"{r['max']:.2f}); {r['fp32_ms']:.2f} ms vs {r['bf16_ms']:.2f} ms", flush=True)
    lines = ["# bfloat16 autocast against float32", "",
             f"Command: `{command}` ({time.strftime('%Y-%m-%d %H:%M')}, one torch thread, torch "
             f"{torch.__version__}, oneDNN {'on' if cpu_bf16 else 'off'}; {cpu_bf16_flags()}). "
             "Each ratio is fp32 "
             f"time / bf16 time over {args.updates} steps, {args.repeats} alternating repeats; "
             f"bf16 is offered only where it is at least {BAR}x and its curves agree with "
             "fp32's.", "", "| part | median | min | max | fp32 ms/step | bf16 ms/step | "
             f"passes {BAR}x |", "|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        lines.append(f"| {name} | {r['median']:.2f}x | {r['min']:.2f}x | {r['max']:.2f}x | "
                     f"{r['fp32_ms']:.2f} | {r['bf16_ms']:.2f} | "
                     f"{'yes' if r['median'] >= BAR else 'no'} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps({"command": command,
                                                         "cpu": cpu_bf16_flags(), **results},
                                                        indent=2))
    text = "\n".join(lines) + "\n"
    args.out.with_suffix(".md").write_text(text)
    print(text)
    return results


if __name__ == "__main__":
    main()
