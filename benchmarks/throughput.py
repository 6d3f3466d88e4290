"""Throughput of every part of a run against plain references, measured in one process.

    python benchmarks/throughput.py

For each torch thread count (default 1 and 2), in this order, so that neighbours see the
same machine state:

1. **Update**: ``SACAgent.update`` against the plain-PyTorch SAC update of
   ``benchmarks/sac_update.py`` (same sizes, pre-sampled batches, alternating).
2. **SAC loop**: a CleanRL-style loop written here (dm_control directly, torch tensors as
   the buffer, the plain update, one update per env step) against the training loop of
   ``recipes/sac.py``, both over the same env steps, random steps included; evaluation and
   checkpointing excluded from the recipe.
3. **Raw env stepping**: uniform random actions through the TorchRL env, no storage.
4. **Phases** of SDP + PEBBLE, PEBBLE, SDP + R-PEBBLE and R-PEBBLE runs at the cpu preset
   with a short schedule (``--random-steps``, ``--unsup-steps``, ``--learning-steps``,
   feedback every ``--feedback-frequency`` steps), read from the trainer's phase timers.
   Random steps are compared with raw env stepping; exploration, SDP's agent update and
   the feedback phase with the CleanRL loop's learning steps (env step + update). The
   feedback phase counts its sessions (query selection, teacher, store, reward training,
   relabels) and checkpoints, the first session included; evaluation is switched off.

5. **End to end** (with ``--reference PATH``, the reference loop's ``pbrl_loop.py``; the
   project does not copy it): the main job (``recipes/pebble.py sdp=true``, cpu preset)
   and the reference loop (``--method sdp --sac_act relu``: the same networks, batch,
   blocks and schedule) started together, one thread each, ``--e2e-pairs`` times; each
   pair's ratio is the library's env steps/s over learning steps 10k-20k (evaluations and
   sessions included) over the reference loop's over the same steps. ``--only-end-to-end``
   runs this part alone and keeps the other parts of the existing report.

Writes ``results/speed/throughput.{md,json}`` with the ratios and the command. Cartpole's
preference preset runs no exploration; the benchmark gives every arm ``--unsup-steps`` of
it so that the phase is measured.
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

import numpy as np
import torch
from dm_control import suite
from torchrl.envs.utils import RandomPolicy

from sac_update import PlainSAC
from sac_update import measure as measure_update
from sdp_torchrl import make_env
from sdp_torchrl.agents import sac_preset
from sdp_torchrl.loop import RewardModelConfig, feedback_preset
from sdp_torchrl.methods import make_trainer
from sdp_torchrl.recipes import compose_config, register_resolvers, run_sac
from sdp_torchrl.training import RunLogger

ROOT = Path(__file__).resolve().parents[1]
ARMS = ("sdp+pebble", "pebble", "sdp+rpebble", "rpebble")


def cleanrl_loop(env_id: str, steps: int, random_steps: int, seed: int) -> dict[str, float]:
    """SAC as a single-file loop: dm_control directly, preallocated tensors as the buffer.

    Returns env steps/s over all steps and over the learning steps alone (env step +
    update each).
    """
    torch.manual_seed(seed)
    domain, task = env_id.split(":", 1)[1].split("-", 1)
    env = suite.load(domain, task, task_kwargs={"random": seed})
    spec = env.action_spec()
    low, high = torch.tensor(spec.minimum), torch.tensor(spec.maximum)
    cfg = sac_preset(env_id, "preference", "cpu")

    def flat(ts) -> torch.Tensor:
        return torch.as_tensor(np.concatenate([np.ravel(v) for v in ts.observation.values()]),
                               dtype=torch.float32)

    timestep = env.reset()
    obs = flat(timestep)
    act_dim = spec.shape[0]
    sac = PlainSAC(obs.numel(), act_dim, cfg.hidden_sizes, cfg.critic_lr, cfg.gamma, cfg.tau,
                   cfg.init_temperature)
    buf_obs = torch.empty(steps, obs.numel())
    buf_next = torch.empty(steps, obs.numel())
    buf_act = torch.empty(steps, act_dim)
    buf_rew = torch.empty(steps)
    buf_term = torch.zeros(steps, dtype=torch.bool)  # DMC episodes only truncate
    start = learn_start = time.perf_counter()
    for t in range(steps):
        if t == random_steps:
            learn_start = time.perf_counter()
        if t < random_steps:
            action = torch.rand(act_dim) * 2 - 1
        else:
            with torch.no_grad():
                action = sac._policy(obs[None])[0][0]
        timestep = env.step((low + (action + 1) * (high - low) / 2).numpy())
        nxt = flat(timestep)
        buf_obs[t], buf_act[t], buf_rew[t], buf_next[t] = obs, action, timestep.reward, nxt
        obs = flat(env.reset()) if timestep.last() else nxt
        if t >= random_steps:
            idx = torch.randint(0, t + 1, (cfg.batch_size,))
            sac.update(buf_obs[idx], buf_act[idx], buf_rew[idx], buf_next[idx], buf_term[idx])
    end = time.perf_counter()
    return {"all": steps / (end - start),
            "learning": (steps - random_steps) / max(end - learn_start, 1e-9)}


def recipe_loop(env_id: str, steps: int, random_steps: int, seed: int) -> float:
    """``recipes/sac.py``'s env steps/s over the same steps (its own measure)."""
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose_config(ROOT / "recipes" / "configs", "sac", [
            f"env_id={env_id}", f"seed={seed}", "scale=cpu", f"total_steps={steps}",
            f"random_steps={random_steps}", f"eval_every={10 * steps}", "eval_episodes=1",
            f"checkpoint_every={10 * steps}", f"run_dir={tmp}", "wandb.mode=disabled",
            "threads=0"])
        return run_sac(cfg)["train_env_steps_per_s"]


def raw_env_rate(env_id: str, steps: int, seed: int) -> float:
    """Random-action env steps/s through the TorchRL env, nothing stored or learned."""
    env = make_env(env_id, seed=seed)
    policy = RandomPolicy(env.action_spec)
    start = time.perf_counter()
    env.rollout(steps, policy, break_when_any_done=False)
    return steps / (time.perf_counter() - start)


def phase_times(arm: str, env_id: str, args: argparse.Namespace, seed: int) -> dict:
    """One short run of ``arm``; the trainer's phase timers and the steps of each phase."""
    feedback = "scalar" if arm.endswith("rpebble") else "preference"
    sdp = arm.startswith("sdp+")
    fb = feedback_preset(env_id, feedback, sdp=sdp, scale="cpu")
    sessions = args.learning_steps // args.feedback_frequency
    fb = fb.override(
        schedule={"random_steps": args.random_steps, "unsup_steps": args.unsup_steps,
                  "learning_steps": args.learning_steps,
                  "feedback_frequency": args.feedback_frequency},
        queries={"budget": fb.queries.per_session * sessions})
    sac_cfg = sac_preset(env_id, feedback, "cpu")
    with tempfile.TemporaryDirectory() as tmp:
        logger = RunLogger(tmp, {}, wandb_mode="disabled")
        trainer = make_trainer("pebble", env_id, sac_cfg, fb, tmp, logger, seed=seed,
                               eval_every=10 ** 9, eval_episodes=1, progress=False)
        summary = trainer.train()
        logger.close()
    agent_update = args.feedback_frequency if sdp else 0
    return {"timings": dict(trainer.timings), "labels": summary["labels"],
            "sessions": summary["sessions"],
            "steps": {"random": args.random_steps, "unsup": args.unsup_steps,
                      "agent_update": agent_update,
                      "feedback_phase": args.learning_steps - agent_update}}


def phase_ratios(run: dict, raw: float, sac_loop: float) -> dict[str, float]:
    """Env steps/s of each phase divided by its reference."""
    t, n = run["timings"], run["steps"]
    feedback_time = t["feedback_phase"] + t.get("first_session", 0.0)
    rates = {"random": n["random"] / t["random"] / raw,
             "unsup": n["unsup"] / t["unsup"] / sac_loop,
             "feedback_phase": n["feedback_phase"] / feedback_time / sac_loop}
    if n["agent_update"]:
        rates["agent_update"] = n["agent_update"] / t["agent_update"] / sac_loop
    # The share of the feedback phase spent outside env steps and agent updates.
    rates["feedback_machinery_share"] = (t["feedback_sessions"] + t.get("checkpoint", 0.0)) / feedback_time
    return rates


def measure(threads: int, args: argparse.Namespace) -> dict:
    torch.set_num_threads(threads)
    print(f"-- {threads} thread(s)", flush=True)
    update = measure_update(threads, args.updates, args.update_repeats)
    print(f"update: ours/plain {update['median_ratio']:.1%}", flush=True)
    clean, recipe = [], []
    for rep in range(args.loop_repeats):
        clean.append(cleanrl_loop(args.env_id, args.loop_steps, args.loop_random_steps, rep))
        recipe.append(recipe_loop(args.env_id, args.loop_steps, args.loop_random_steps, rep))
        print(f"loop {rep}: cleanrl {clean[-1]['all']:.1f}/s, recipe {recipe[-1]:.1f}/s",
              flush=True)
    raw = raw_env_rate(args.env_id, args.raw_steps, 0)
    sac_loop = statistics.median(c["learning"] for c in clean)
    arms = {}
    for arm in args.arms:
        run = phase_times(arm, args.env_id, args, seed=0)
        run["ratios"] = phase_ratios(run, raw, sac_loop)
        arms[arm] = run
        print(f"{arm}: " + ", ".join(f"{k} {v:.1%}" for k, v in run["ratios"].items()),
              flush=True)
    return {"threads": threads, "update": update,
            "loop": {"cleanrl": clean, "recipe": recipe,
                     "ratio": statistics.median(recipe) / statistics.median(c["all"] for c in clean)},
            "raw_env_steps_per_s": raw, "sac_loop_learning_steps_per_s": sac_loop,
            "arms": arms}


def _library_rate(run_dir: Path, start: int, end: int) -> float:
    """Env steps/s of a pebble-recipe run between two evaluation steps (from the wall-clock
    column of its metrics.csv)."""
    import csv

    with (run_dir / "metrics.csv").open() as f:
        times = {int(r["step"]): float(r["wall_time"]) for r in csv.DictReader(f)
                 if r["key"] == "eval/score"}
    return (end - start) / (times[end] - times[start])


def _reference_rate(out: Path, start: int, end: int) -> float:
    """The same from the reference loop's JSON line (its evaluations count learning steps)."""
    log = json.loads(out.read_text().splitlines()[-1])["log"]
    times = {r["step"]: r["t"] for r in log if "step" in r}
    return (end - start) / (times[end] - times[start])


def end_to_end(reference: Path, pairs: int, env_id: str) -> dict:
    """The main job's learning phase beside the reference loop's, ``pairs`` times."""
    import subprocess

    domain, task = env_id.split(":", 1)[1].split("-", 1)
    random_steps = 50_000  # both: the preset's random steps, before the learning window
    rows = []
    for pair in range(pairs):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            env = {**__import__("os").environ, "OMP_NUM_THREADS": "1"}
            ours = [sys.executable, str(ROOT / "recipes" / "pebble.py"), "sdp=true",
                    f"env_id={env_id}", f"seed={pair}", "threads=1",
                    "fb.schedule.learning_steps=20000", "eval_every=10000", "eval_episodes=5",
                    "wandb.mode=disabled", "progress=false", "plot=false",
                    f"run_dir={tmp / 'ours'}"]
            ref = [sys.executable, str(reference), "--method", "sdp", "--sac_act", "relu",
                   "--seed", str(pair), "--steps", "20000", "--domain", domain, "--task", task,
                   "--out", str(tmp / "ref.jsonl")]
            procs = [subprocess.Popen(c, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True) for c in (ours, ref)]
            for proc, cmd in zip(procs, (ours, ref), strict=True):
                _, err = proc.communicate()
                if proc.returncode:
                    sys.exit(f"{shlex.join(cmd)} failed:\n{err[-2000:]}")
            lib = _library_rate(tmp / "ours", random_steps + 10_000, random_steps + 20_000)
            refr = _reference_rate(tmp / "ref.jsonl", 10_000, 20_000)
        rows.append({"pair": pair, "library": lib, "reference": refr, "ratio": lib / refr})
        print(f"end to end, pair {pair}: library {lib:.1f}/s, reference {refr:.1f}/s, "
              f"{lib / refr:.1%}", flush=True)
    ratios = [r["ratio"] for r in rows]
    return {"pairs": rows, "min": min(ratios), "median": statistics.median(ratios),
            "max": max(ratios),
            "commands": [shlex.join(["python", "recipes/pebble.py", *ours[2:-1],
                                     "run_dir=<tmp>"]),
                         shlex.join(["python", "<reference>/pbrl_loop.py", *ref[2:-2],
                                     "--out", "<tmp>"])]}


TIMERS = ("random", "unsup", "pretrain", "agent_update", "first_session", "feedback_phase",
          "feedback_sessions", "reward_training", "relabel", "checkpoint")


def report(result: dict) -> str:
    a = result["args"]
    lines = [
        "# Throughput: every part of a run against plain references", "",
        f"Command: `{result['command']}` ({result['date']}, 2-core machine, torch "
        f"{torch.__version__}).", "",
        f"`{a['env_id']}`, cpu preset ({result['sizes']}). Each ratio is ours / reference "
        "measured in the same process minutes apart; the targets are issue 23's.", "",
        "| threads | SAC update: ours / plain | SAC loop: recipe / CleanRL-style | raw env "
        "(steps/s) | CleanRL learning steps (steps/s) |", "|---|---|---|---|---|"]
    for r in result["runs"]:
        lines.append(f"| {r['threads']} | {r['update']['median_ratio']:.1%} (target 100%) | "
                     f"{r['loop']['ratio']:.1%} (target 100%) | {r['raw_env_steps_per_s']:.0f} | "
                     f"{r['sac_loop_learning_steps_per_s']:.1f} |")
    lines += ["", f"Phases, from short runs ({a['random_steps']} random steps, "
              f"{a['unsup_steps']} exploration steps, {a['learning_steps']} learning steps, "
              f"a session every {a['feedback_frequency']} steps: "
              f"{5000 // a['feedback_frequency']}x the cpu preset's session density). Random "
              "steps against raw env stepping, the rest against the CleanRL loop's learning "
              "steps; the feedback phase includes its sessions and checkpoints.", "",
              "| threads | arm | random (target 50%) | exploration (target 90%) | SDP agent "
              "update | feedback phase (target 95%) | feedback machinery share | labels |",
              "|---|---|---|---|---|---|---|---|"]
    for r in result["runs"]:
        for arm, run in r["arms"].items():
            q = run["ratios"]
            au = f"{q['agent_update']:.1%}" if "agent_update" in q else "-"
            lines.append(f"| {r['threads']} | {arm} | {q['random']:.1%} | {q['unsup']:.1%} | {au} "
                         f"| {q['feedback_phase']:.1%} | {q['feedback_machinery_share']:.1%} "
                         f"| {run['labels']} |")
    lines += ["", "Seconds per phase (trainer timers; `feedback_sessions` holds reward "
              "training and relabels):", "",
              "| threads | arm | " + " | ".join(TIMERS) + " |",
              "|---|---|" + "---|" * len(TIMERS)]
    for r in result["runs"]:
        for arm, run in r["arms"].items():
            t = run["timings"]
            lines.append(f"| {r['threads']} | {arm} | "
                         + " | ".join(f"{t.get(k, 0.0):.1f}" for k in TIMERS) + " |")
    e2e = result.get("end_to_end")
    if e2e:
        lines += ["", "End to end: the main job's learning phase (learning steps 10k-20k, its "
                  "sessions and evaluations included) beside the reference loop's, the two "
                  f"started together, one thread each, {len(e2e['pairs'])} pairs (target "
                  "≥ 95%):", "", "| | min | median | max | library env steps/s | reference "
                  "env steps/s |", "|---|---|---|---|---|---|",
                  f"| library / reference | {e2e['min']:.1%} | {e2e['median']:.1%} | "
                  f"{e2e['max']:.1%} | "
                  + ", ".join(f"{r['library']:.1f}" for r in e2e["pairs"]) + " | "
                  + ", ".join(f"{r['reference']:.1f}" for r in e2e["pairs"]) + " |", "",
                  "The pair's commands:", "", *[f"    {c}" for c in e2e["commands"]]]
        if "command" in e2e:
            when = f" ({e2e['date']})" if "date" in e2e else ""
            lines += ["", f"Measured by `{e2e['command']}`{when}."]
    return "\n".join(lines) + "\n"


READING = "\n## Reading\n"


def write_report(path: Path, text: str) -> str:
    """Write the generated ``text`` to ``path``, keeping the hand-written ``## Reading``
    section of the file it replaces: the numbers are regenerated, what they mean is not."""
    old = path.read_text() if path.is_file() else ""
    if READING in old:
        text = text.rstrip("\n") + "\n" + old[old.index(READING):]
    path.write_text(text)
    return text


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default="dmc:cartpole-swingup")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--update-repeats", type=int, default=3)
    parser.add_argument("--loop-steps", type=int, default=3000)
    parser.add_argument("--loop-random-steps", type=int, default=1000)
    parser.add_argument("--loop-repeats", type=int, default=2)
    parser.add_argument("--raw-steps", type=int, default=5000)
    parser.add_argument("--random-steps", type=int, default=50_000,
                        help="the preset's 50k by default: the exploration's k-NN runs over every "
                             "stored state, so a smaller buffer would flatter it")
    parser.add_argument("--unsup-steps", type=int, default=1000)
    parser.add_argument("--learning-steps", type=int, default=5000)
    parser.add_argument("--feedback-frequency", type=int, default=1000)
    parser.add_argument("--arms", nargs="+", choices=ARMS, default=list(ARMS),
                        help="the runs whose phases are timed (default: all four)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "throughput")
    parser.add_argument("--reference", type=Path, default=None,
                        help="the reference loop's pbrl_loop.py: adds the end-to-end row")
    parser.add_argument("--e2e-pairs", type=int, default=3)
    parser.add_argument("--only-end-to-end", action="store_true",
                        help="run only the end-to-end row; keep the rest of the existing report")
    args = parser.parse_args(argv)
    register_resolvers()
    command = "python benchmarks/throughput.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    if args.reference is not None and not args.reference.is_file():
        sys.exit(f"--reference {args.reference}: no such file; give the reference loop's "
                 "pbrl_loop.py.")
    if args.only_end_to_end:
        if args.reference is None:
            sys.exit("--only-end-to-end needs --reference PATH (the reference loop).")
        result = json.loads(args.out.with_suffix(".json").read_text())
        result["end_to_end"] = end_to_end(args.reference, args.e2e_pairs, args.env_id)
        result["end_to_end"].update(command=command, date=time.strftime("%Y-%m-%d %H:%M"))
        args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
        text = write_report(args.out.with_suffix(".md"), report(result))
        print(text)
        return result
    runs = [measure(t, args) for t in args.threads]
    sac_cfg, rm = sac_preset(args.env_id, "preference", "cpu"), RewardModelConfig()
    sizes = (f"SAC {len(sac_cfg.hidden_sizes)}x{sac_cfg.hidden_sizes[0]}, batch "
             f"{sac_cfg.batch_size}; reward model {rm.num_members}x"
             f"({len(rm.hidden_sizes)}x{rm.hidden_sizes[0]})")
    result = {"command": command, "date": time.strftime("%Y-%m-%d %H:%M"), "sizes": sizes,
              "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
              "runs": runs}
    if args.reference is not None:
        result["end_to_end"] = end_to_end(args.reference, args.e2e_pairs, args.env_id)
        result["end_to_end"]["date"] = result["date"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    text = write_report(args.out.with_suffix(".md"), report(result))
    print(text)
    return result


if __name__ == "__main__":
    main()
