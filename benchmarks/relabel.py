"""Relabelling throughput: ``relabel_buffer_`` against a bare-matmul roofline and the reference loop.

PEBBLE-style methods relabel the whole agent buffer after every reward update, so the cost
of one pass over 1M transitions sets how often a run can afford to update the reward model.
This script measures, in one process and on the same buffer (an ``AgentReplayBuffer`` built
by ``make_agent_buffer``, so the real code path runs), the median over ``--repeats`` of:

a. ``relabel_buffer_`` in float32 at its default chunk size and at a few others;
b. ``relabel_buffer_(..., bf16=True)``, with its max and mean absolute error against the
   float32 labels of the same rows;
c. the reference code's way: a Python loop over batches of 200 rows and over members, each
   member's MLP run with its own slice of the stacked weights, then the member mean;
d. the roofline: the best of bare matmul chains with the same layer shapes (``baddbmm`` on
   the stacked weights, or one ``addmm`` chain per member), over a few chunk sizes, on
   inputs already concatenated in memory: no buffer reads, no writes, no mean/std.

Inputs are walker-sized (observation 24, action 6) and the model is the library's default
``RewardEnsemble`` (3 members, 4x128, leaky ReLU, tanh output). With CUDA available, (a)
and (c) are also run on the GPU. Results go to ``<out>.md`` (table, command, date) and
``<out>.json``.

    python benchmarks/relabel.py                       # 1M rows, 3 repeats, all cores
    python benchmarks/relabel.py --rows 20000 --repeats 1 --out /tmp/relabel   # smoke run
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

import torch
import torch.nn.functional as F
from tensordict import TensorDict

from sdp_torchrl.data import AgentReplayBuffer, make_agent_buffer
from sdp_torchrl.rewards import RewardEnsemble, relabel_buffer_

ROOT = Path(__file__).resolve().parents[1]

OBS_DIM, ACTION_DIM = 24, 6  # walker
REFERENCE_BATCH = 200  # rows per model call in the reference code's relabel loop
# Small chunks too: with 128-wide layers, a chunk's [M, chunk, 128] activations stay in
# cache up to a few thousand rows, and tiny runs showed small chunks much faster.
RELABEL_CHUNKS = (1_024, 4_096, 16_384, 65_536, 262_144)
DEFAULT_CHUNK = inspect.signature(relabel_buffer_).parameters["chunk_size"].default
ROOFLINE_CHUNKS = (1_024, 4_096, 16_384, 65_536)
TARGET_PCT = 85.0
# Rows per extend when filling the buffer: a few big writes, as a long run's buffer holds.
FILL_CHUNK = 250_000


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info(threads: int) -> dict:
    cuda = torch.cuda.is_available()
    return {
        "torch": torch.__version__,
        "threads": threads,
        "cpu": cpu_model(),
        "cpu_cores_available": len(os.sched_getaffinity(0)),
        "cuda_available": cuda,
        "gpu": torch.cuda.get_device_name(0) if cuda else None,
        "python": platform.python_version(),
    }


def flops_per_row(model: RewardEnsemble) -> int:
    """Multiply-adds x 2 of one row through every member (bias and activations ignored)."""
    return sum(2 * layer.in_features * layer.out_features * model.num_members
               for layer in model.layers)


def median_time(fn: Callable[[], object], repeats: int, sync: Callable[[], None]) -> list[float]:
    """Wall times of ``repeats`` calls after one untimed warm-up call."""
    fn()
    sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - start)
    return times


def random_rows(n: int, gen: torch.Generator, first_traj: int) -> TensorDict:
    traj = torch.arange(n) // 1000 + first_traj  # 1000-step episodes, as DMControl's
    return TensorDict({
        "observation": torch.randn(n, OBS_DIM, generator=gen),
        "action": torch.rand(n, ACTION_DIM, generator=gen) * 2 - 1,
        ("next", "learned_reward"): torch.zeros(n, 1),
        ("next", "learned_reward_std"): torch.zeros(n, 1),
        ("collector", "traj_ids"): traj,
    }, batch_size=[n])


def fill(buffer: AgentReplayBuffer, rows: int, seed: int) -> None:
    gen = torch.Generator().manual_seed(seed)
    for start in range(0, rows, FILL_CHUNK):
        n = min(FILL_CHUNK, rows - start)
        buffer.extend(random_rows(n, gen, start // 1000))


def stored(buffer: AgentReplayBuffer, key) -> torch.Tensor:
    return buffer.rows().get(key)


def stacked_weights(model: RewardEnsemble, device) -> list[tuple[torch.Tensor, torch.Tensor]]:
    return [(layer.weight.detach().to(device), layer.bias.detach().to(device))
            for layer in model.layers]


@torch.no_grad()
def reference_relabel(buffer: AgentReplayBuffer, weights, rows: int | None = None) -> None:
    """The reference code's relabel: batches of 200 rows, a Python loop over members.

    Each member's MLP uses its own weights ``W[m]``, ``b[m]`` sliced from the stacked ones;
    the member outputs are averaged and written back into the buffer.
    """
    obs, act = stored(buffer, "observation"), stored(buffer, "action")
    reward = stored(buffer, ("next", "learned_reward"))
    n = len(obs) if rows is None else rows
    members = weights[0][0].shape[0]
    for start in range(0, n, REFERENCE_BATCH):
        x_in = torch.cat([obs[start:start + REFERENCE_BATCH], act[start:start + REFERENCE_BATCH]], -1)
        outs = []
        for m in range(members):
            x = x_in
            for weight, bias in weights[:-1]:
                x = F.leaky_relu(x @ weight[m] + bias[m], 0.01)
            weight, bias = weights[-1]
            outs.append(torch.tanh(x @ weight[m] + bias[m]))
        reward[start:start + REFERENCE_BATCH] = torch.stack(outs).mean(0)


@torch.no_grad()
def chain_baddbmm(x: torch.Tensor, weights, chunk: int) -> None:
    members = weights[0][0].shape[0]
    for start in range(0, x.shape[0], chunk):
        h = x[start:start + chunk].unsqueeze(0).expand(members, -1, -1)
        for weight, bias in weights[:-1]:
            h = F.leaky_relu_(torch.baddbmm(bias, h, weight), 0.01)
        torch.tanh_(torch.baddbmm(weights[-1][1], h, weights[-1][0]))


@torch.no_grad()
def chain_per_member(x: torch.Tensor, weights, chunk: int) -> None:
    members = weights[0][0].shape[0]
    for start in range(0, x.shape[0], chunk):
        xc = x[start:start + chunk]
        for m in range(members):
            h = xc
            for weight, bias in weights[:-1]:
                h = F.leaky_relu_(torch.addmm(bias[m], h, weight[m]), 0.01)
            torch.tanh_(torch.addmm(weights[-1][1][m], h, weights[-1][0][m]))


def entry(name: str, times: list[float], rows: int, flops: int, **extra) -> dict:
    median = statistics.median(times)
    tps = rows / median
    return {"name": name, **extra, "times_s": times, "median_s": median,
            "transitions_per_s": tps, "gflops": tps * flops / 1e9}


def run_cpu(args: argparse.Namespace, model: RewardEnsemble, flops: int) -> tuple[list[dict], dict]:
    rows, repeats = args.rows, args.repeats
    no_sync = lambda: None  # noqa: E731
    buffer = make_agent_buffer(rows, 256, memmap=False)
    fill(buffer, rows, args.seed)
    results = []

    # (a) float32 relabel_buffer_ at several chunk sizes.
    for chunk in RELABEL_CHUNKS:
        times = median_time(lambda c=chunk: relabel_buffer_(buffer, model, chunk_size=c),
                            repeats, no_sync)
        results.append(entry("relabel_buffer_ f32", times, rows, flops, chunk_size=chunk,
                             default=chunk == DEFAULT_CHUNK))
    # (a') the same at the default chunk with the batched kernels the GPU path uses.
    model.cpu_inference_per_member = False
    times = median_time(lambda: relabel_buffer_(buffer, model), repeats, no_sync)
    model.cpu_inference_per_member = True
    results.append(entry("relabel_buffer_ f32 batched kernels", times, rows, flops,
                         chunk_size=DEFAULT_CHUNK))
    relabel_buffer_(buffer, model)
    ref_mean = stored(buffer, ("next", "learned_reward")).clone()
    ref_std = stored(buffer, ("next", "learned_reward_std")).clone()

    # (b) bf16 autocast, same rows; its labels are compared with the float32 ones.
    times = median_time(lambda: relabel_buffer_(buffer, model, bf16=True), repeats, no_sync)
    results.append(entry("relabel_buffer_ bf16", times, rows, flops, chunk_size=DEFAULT_CHUNK))
    err = (stored(buffer, ("next", "learned_reward")) - ref_mean).abs()
    err_std = (stored(buffer, ("next", "learned_reward_std")) - ref_std).abs()
    bf16_errors = {
        "bf16_max_abs_err": float(err.max()), "bf16_mean_abs_err": float(err.mean()),
        "bf16_std_max_abs_err": float(err_std.max()),
        "f32_reward_abs_mean": float(ref_mean.abs().mean()),
        "f32_reward_std_over_rows": float(ref_mean.std()),
    }

    # (c) the reference loop; checked against relabel_buffer_ so both compute the same thing.
    weights = stacked_weights(model, "cpu")
    times = median_time(lambda: reference_relabel(buffer, weights), repeats, no_sync)
    results.append(entry("reference loop (200 rows x members)", times, rows, flops,
                         chunk_size=REFERENCE_BATCH))
    loop_diff = float((stored(buffer, ("next", "learned_reward")) - ref_mean).abs().max())

    # (d) roofline: bare matmul chains on pre-concatenated inputs.
    x = torch.cat([stored(buffer, "observation"), stored(buffer, "action")], -1).contiguous()
    for name, chain in (("roofline baddbmm", chain_baddbmm), ("roofline per-member addmm", chain_per_member)):
        # A chunk beyond the data is one call over all rows: measure that once.
        for chunk in sorted({min(c, rows) for c in ROOFLINE_CHUNKS}):
            times = median_time(lambda c=chunk, f=chain: f(x, weights, c), repeats, no_sync)
            results.append(entry(name, times, rows, flops, chunk_size=chunk))

    default = next(r for r in results if r.get("default"))
    bf16 = next(r for r in results if r["name"] == "relabel_buffer_ bf16")
    loop = next(r for r in results if r["name"].startswith("reference loop"))
    roof = max((r for r in results if r["name"].startswith("roofline")),
               key=lambda r: r["transitions_per_s"])
    best_f32 = max((r for r in results if r["name"] == "relabel_buffer_ f32"),
                   key=lambda r: r["transitions_per_s"])
    pct = 100.0 * default["transitions_per_s"] / roof["transitions_per_s"]
    summary = {
        "f32_default_transitions_per_s": default["transitions_per_s"],
        "f32_best_transitions_per_s": best_f32["transitions_per_s"],
        "f32_best_chunk_size": best_f32["chunk_size"],
        "roofline_transitions_per_s": roof["transitions_per_s"],
        "roofline_variant": f"{roof['name']} @ chunk {roof['chunk_size']}",
        "f32_pct_of_roofline": pct,
        "f32_best_pct_of_roofline": 100.0 * best_f32["transitions_per_s"] / roof["transitions_per_s"],
        "target_pct_of_roofline": TARGET_PCT,
        "meets_target": pct >= TARGET_PCT,
        "bf16_transitions_per_s": bf16["transitions_per_s"],
        "bf16_speedup": bf16["transitions_per_s"] / default["transitions_per_s"],
        **bf16_errors,
        "loop_transitions_per_s": loop["transitions_per_s"],
        "f32_speedup_over_loop": default["transitions_per_s"] / loop["transitions_per_s"],
        "loop_max_abs_diff_vs_f32": loop_diff,
    }
    return results, summary


def run_device(args: argparse.Namespace, model: RewardEnsemble, flops: int,
               device: str) -> dict:
    """(a) against (c) on ``device``: the buffer's storage and the model live there."""
    from torchrl.data import LazyTensorStorage
    from torchrl.data.replay_buffers.samplers import RandomSampler
    from torchrl.data.replay_buffers.writers import RoundRobinWriter

    rows, repeats = args.rows, args.repeats
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    buffer = AgentReplayBuffer(storage=LazyTensorStorage(rows, device=device),
                               sampler=RandomSampler(), writer=RoundRobinWriter(), batch_size=256)
    fill(buffer, rows, args.seed)
    dev_model = RewardEnsemble(OBS_DIM, ACTION_DIM).to(device)
    dev_model.load_state_dict(model.state_dict())
    relabel = entry("relabel_buffer_ f32", median_time(
        lambda: relabel_buffer_(buffer, dev_model), repeats, sync), rows, flops,
        chunk_size=DEFAULT_CHUNK)
    weights = stacked_weights(dev_model, device)
    loop = entry("reference loop (200 rows x members)", median_time(
        lambda: reference_relabel(buffer, weights), repeats, sync), rows, flops,
        chunk_size=REFERENCE_BATCH)
    return {"device": device,
            "name": torch.cuda.get_device_name(0) if device.startswith("cuda") else device,
            "results": [relabel, loop],
            "speedup_over_loop": relabel["transitions_per_s"] / loop["transitions_per_s"]}


def fmt_rate(x: float) -> str:
    return f"{x / 1e6:.2f} M/s" if x >= 1e6 else f"{x / 1e3:.1f} k/s"


def table(results: list[dict]) -> list[str]:
    lines = ["| method | chunk | median s | transitions/s | GFLOP/s |",
             "|---|---:|---:|---:|---:|"]
    for r in results:
        name = r["name"] + (" (default)" if r.get("default") else "")
        lines.append(f"| {name} | {r['chunk_size']:,} | {r['median_s']:.4f} | "
                     f"{fmt_rate(r['transitions_per_s'])} | {r['gflops']:.1f} |")
    return lines


def write_markdown(path: Path, data: dict) -> None:
    s, m, c = data["summary"], data["machine"], data["config"]
    lines = [
        "# Relabelling throughput",
        "",
        f"Date: {data['date']}  ",
        f"Command: `{data['command']}`  ",
        f"Machine: {m['cpu']}, {m['threads']} torch thread(s), torch {m['torch']}, "
        f"GPU: {m['gpu'] or 'none'}  ",
        f"Buffer: {c['rows']:,} rows (observation {c['obs_dim']}, action {c['action_dim']}); "
        f"model: {c['members']} members x {c['hidden_sizes']}, "
        f"{c['flops_per_row']:,} FLOP/row; median of {c['repeats']} repeat(s).",
        "",
        *table(data["results"]),
        "",
        f"- float32 `relabel_buffer_` (default chunk): {fmt_rate(s['f32_default_transitions_per_s'])}"
        f", **{s['f32_pct_of_roofline']:.1f}% of the roofline** "
        f"({fmt_rate(s['roofline_transitions_per_s'])}, {s['roofline_variant']}); "
        f"target >= {s['target_pct_of_roofline']:.0f}%: {'met' if s['meets_target'] else 'NOT met'}. "
        f"Best chunk {s['f32_best_chunk_size']:,}: {s['f32_best_pct_of_roofline']:.1f}%.",
        f"- bf16 autocast: {s['bf16_speedup']:.2f}x float32; error against float32 on the same "
        f"rows: max {s['bf16_max_abs_err']:.2e}, mean {s['bf16_mean_abs_err']:.2e} "
        f"(float32 rewards: mean |r| {s['f32_reward_abs_mean']:.3f}, std over rows "
        f"{s['f32_reward_std_over_rows']:.3f}; an untrained model, so errors are indicative).",
        f"- Reference loop: {fmt_rate(s['loop_transitions_per_s'])}; `relabel_buffer_` runs at "
        f"{s['f32_speedup_over_loop']:.2f}x its throughput (max label difference "
        f"{s['loop_max_abs_diff_vs_f32']:.1e}).",
    ]
    lines += [
        "",
        "Roofline: bare matmul chains (in-place activations, inputs pre-concatenated, nothing "
        "read from or written to the buffer, no mean/std), best over variants and chunks. "
        "`relabel_buffer_` also reads the storage, concatenates, takes the member mean and "
        "std and writes both back; the reference loop writes the mean only.",
    ]
    if data.get("device"):
        d = data["device"]
        lines += ["", f"## {d['name']}", "", *table(d["results"]), "",
                  f"`relabel_buffer_` runs at {d['speedup_over_loop']:.2f}x the reference loop's throughput on {d['device']}."]
    if data.get("load_note"):
        lines += ["", data["load_note"]]
    path.write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--rows", type=int, default=1_000_000, help="transitions in the buffer")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per method (median)")
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)),
                        help="torch threads (default: all available cores)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the model and the data")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "relabel",
                        help="path base of the results: <out>.md and <out>.json")
    parser.add_argument("--no-gpu", action="store_true", help="skip the GPU comparison")
    args = parser.parse_args(argv)
    if args.rows < 1 or args.repeats < 1:
        parser.error("--rows and --repeats must be positive")
    command = shlex.join(["python", "benchmarks/relabel.py", *(sys.argv[1:] if argv is None else argv)])

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    model = RewardEnsemble(OBS_DIM, ACTION_DIM).eval()
    flops = flops_per_row(model)
    info = machine_info(args.threads)
    print(f"torch {info['torch']}, {args.threads} thread(s), CPU: {info['cpu']}, "
          f"CUDA: {info['gpu'] or 'not available'}", flush=True)
    load = list(os.getloadavg())

    results, summary = run_cpu(args, model, flops)
    device = None
    if torch.cuda.is_available() and not args.no_gpu:
        device = run_device(args, model, flops, "cuda")

    data = {
        "command": command,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": info,
        "load_average_at_start": load,
        "config": {"rows": args.rows, "repeats": args.repeats, "obs_dim": OBS_DIM,
                   "action_dim": ACTION_DIM, "members": model.num_members,
                   "hidden_sizes": list(model.hidden_sizes), "activation": model.activation,
                   "output_activation": model.output_activation, "flops_per_row": flops,
                   "default_chunk_size": DEFAULT_CHUNK, "reference_batch": REFERENCE_BATCH},
        "results": results,
        "summary": summary,
        "device": device,
    }
    if load[0] > args.threads:
        data["load_note"] = (f"Load average {load[0]:.2f} at start exceeded the {args.threads} "
                             "thread(s): other processes shared the cores; absolute rates are low.")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(data, indent=2))
    write_markdown(args.out.with_suffix(".md"), data)

    for line in table(results):
        print(line)
    print(f"float32 relabel: {fmt_rate(summary['f32_default_transitions_per_s'])} = "
          f"{summary['f32_pct_of_roofline']:.1f}% of roofline "
          f"({fmt_rate(summary['roofline_transitions_per_s'])}); bf16 {summary['bf16_speedup']:.2f}x "
          f"(max err {summary['bf16_max_abs_err']:.1e}, mean {summary['bf16_mean_abs_err']:.1e}); "
          f"loop {fmt_rate(summary['loop_transitions_per_s'])}")
    if device:
        print(f"{device['name']}: relabel_buffer_ {device['speedup_over_loop']:.1f}x the loop")
    print(f"wrote {args.out.with_suffix('.md')} and {args.out.with_suffix('.json')}")
    return data


if __name__ == "__main__":
    main()
