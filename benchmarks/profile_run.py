"""Where a feedback run's time goes: one short SDP + PEBBLE run under cProfile.

    python benchmarks/profile_run.py                      # cartpole, cpu preset, 1 thread
    python benchmarks/profile_run.py --arm pebble --learning-steps 10000

The run is the cpu preset with a short schedule (``--random-steps`` then
``--learning-steps``, a session every ``--feedback-frequency`` steps, no evaluation). The
report gives, for each part of the loop, its cumulative time as a share of the whole run
and of the learning steps (SDP's agent update phase and the feedback phase), then the
functions with the most time of their own. It writes ``results/speed/profile_run.md`` with the
command. cProfile adds a cost per Python call, so parts made of many small calls (the env
stack, TensorDict plumbing) read larger here than in an unprofiled run; compare parts
within this file, and take speed ratios from ``benchmarks/throughput.py``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import shlex
import sys
import tempfile
import time
from pathlib import Path

import torch

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods import make_trainer
from sdp_torchrl.training import RunLogger

ROOT = Path(__file__).resolve().parents[1]

# (label, file fragment, function name): the loop's parts, as the profile names them.
PARTS = [
    ("SAC update (SACAgent.update)", "sdp_torchrl/agents/", "update"),
    ("agent buffer sample", "torchrl/data/replay_buffers/replay_buffers/tensordict.py", "sample"),
    ("collector: one batch (env steps + actor)", "torchrl/collectors/", "rollout"),
    ("env step (TorchRL env stack)", "torchrl/envs/common.py", "step"),
    ("dm_control physics step", "dm_control/rl/control.py", "step"),
    ("actor forward in the collector", "tensordict/nn/common.py", "forward"),
    ("store a batch (agent buffer, pool)", "sdp_torchrl/loop/_trainer.py", "_store"),
    ("feedback sessions", "sdp_torchrl/loop/_trainer.py", "feedback_session"),
    ("reward training", "sdp_torchrl/loop/_trainer.py", "fit_reward"),
    ("relabel the agent buffer", "sdp_torchrl/loop/_trainer.py", "_relabel"),
    ("checkpoints", "sdp_torchrl/loop/_trainer.py", "save"),
    ("random steps", "sdp_torchrl/loop/_trainer.py", "collect_random"),
    ("SDP: reward pre-training", "sdp_torchrl/loop/_trainer.py", "pretrain_reward"),
    ("SDP: agent update phase", "sdp_torchrl/loop/_trainer.py", "agent_update"),
    ("feedback phase", "sdp_torchrl/loop/_trainer.py", "feedback_phase"),
]


def part_times(stats: pstats.Stats) -> dict[str, float]:
    """Each part's cumulative seconds (summed over the profile's entries that match it; a
    part that calls itself is counted once by cProfile's cumulative time)."""
    out = {}
    for label, fragment, name in PARTS:
        out[label] = sum(entry[3] for (file, _, func), entry in stats.stats.items()
                         if fragment in file and func == name)
    return out


def profile(arm: str, env_id: str, args: argparse.Namespace) -> tuple[pstats.Stats, float]:
    sdp = arm.startswith("sdp+")
    fb = feedback_preset(env_id, "preference", sdp=sdp, scale="cpu")
    sessions = args.learning_steps // args.feedback_frequency
    fb = fb.override(schedule={"random_steps": args.random_steps, "unsup_steps": 0,
                               "learning_steps": args.learning_steps,
                               "feedback_frequency": args.feedback_frequency},
                     queries={"budget": fb.queries.per_session * sessions})
    sac_cfg = sac_preset(env_id, "preference", "cpu")
    with tempfile.TemporaryDirectory() as tmp:
        logger = RunLogger(tmp, {}, wandb_mode="disabled")
        trainer = make_trainer("pebble", env_id, sac_cfg, fb, tmp, logger, seed=0,
                               eval_every=10 ** 9, eval_episodes=1, progress=False)
        profiler = cProfile.Profile()
        start = time.perf_counter()
        profiler.enable()
        trainer.train()
        profiler.disable()
        wall = time.perf_counter() - start
        logger.close()
    return pstats.Stats(profiler), wall


def report(arm: str, env_id: str, stats: pstats.Stats, wall: float, command: str,
           top: int) -> str:
    parts = part_times(stats)
    learning = parts["SDP: agent update phase"] + parts["feedback phase"]
    lines = [f"# Where a run's time goes: {arm}, `{env_id}`, cpu preset, under cProfile", "",
             f"Command: `{command}` ({time.strftime('%Y-%m-%d %H:%M')}, torch "
             f"{torch.__version__}, {torch.get_num_threads()} thread(s)). Whole run "
             f"{wall:.0f} s under the profiler.", "",
             "| part | seconds | share of the run | share of the learning steps |",
             "|---|---|---|---|"]
    for label, seconds in parts.items():
        lines.append(f"| {label} | {seconds:.1f} | {seconds / wall:.1%} | "
                     f"{seconds / learning:.1%} |" if learning else
                     f"| {label} | {seconds:.1f} | {seconds / wall:.1%} | - |")
    buffer = io.StringIO()
    stats.stream = buffer
    stats.sort_stats("tottime").print_stats(top)
    body = buffer.getvalue()
    table = body[body.index("ncalls"):] if "ncalls" in body else body
    lines += ["", "Parts overlap (the collector's batch holds the env steps and the actor; the "
              "feedback phase holds everything after the random steps and SDP's phases). "
              "cProfile's per-call cost inflates parts of many small calls.", "",
              f"The {top} functions with the most time of their own:", "", "```",
              table.rstrip().replace(str(Path(sys.prefix)), "<venv>"), "```"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", default="sdp+pebble", choices=["sdp+pebble", "pebble"])
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--random-steps", type=int, default=5_000)
    parser.add_argument("--learning-steps", type=int, default=6_000)
    parser.add_argument("--feedback-frequency", type=int, default=2_000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "profile_run.md")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    stats, wall = profile(args.arm, args.env_id, args)
    command = "python benchmarks/profile_run.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    text = report(args.arm, args.env_id, stats, wall, command.strip(), args.top)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
