"""PEBBLE and SDP + PEBBLE as one short loop of the library's pieces, no trainer.

    python experiments/diagnostics/minimal_loop.py --arm sdp --seed 0            # 50k random + 100k learning
    python experiments/diagnostics/minimal_loop.py --arm pebble --seed 0
    python experiments/diagnostics/minimal_loop.py --arm sdp --seed 0 --per-step --leaky-output
    python experiments/diagnostics/minimal_loop.py --tiny                        # a smoke run of seconds

The reference for the bisection of issue "The paper's effect, shown": an independent loop
of this shape showed SDP + PEBBLE 554 ± 26 against PEBBLE 159 ± 13 on cartpole-swingup
(3 seeds, 48 labels, 100k learning steps). Here it is rebuilt from ``sdp_torchrl``'s own
pieces (``make_env``, ``collect_suboptimal``, ``RewardEnsemble``, ``pretrain_reward_model``,
``make_agent_buffer``, ``LearnedReward``, ``SACAgent`` on the cpu preset, ``QueryPool``, the
oracle teacher, ``FeedbackStore``, ``fit_reward_model``, ``relabel_buffer_``, ``evaluate``),
so that a difference between it and ``recipes/pebble.py`` is a difference of the trainer's
code paths, not of the parts. Its schedule, as that loop's:

- 50k random transitions in both arms' agent buffers; the baseline's also enter its pool;
- SDP: per-transition MSE to r_min (at most 20 epochs, stop below 1e-4), then agent updates
  from step 0 and the first session after 5000 learning steps; PEBBLE: the first session
  after 1000 steps of its untrained actor (no update before it);
- 8 queries every 5000 steps until 48 labels; reward epochs up to 50 (stop above 0.97
  accuracy); the whole buffer relabelled after every reward update;
- block collection (1000 steps, then 1000 updates) unless ``--per-step``; a tanh reward
  output in every phase unless ``--leaky-output`` (the paper's feedback-phase output);
- no exploration phase and no critic reset; evaluation every 10k steps, 5 episodes.

It writes ``--out`` (JSON: the curve, the final return, the command) and prints one line
per evaluation.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
import time
from pathlib import Path

import torch

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.data import (
    PRIOR_KEY,
    TRAJ_KEY,
    collect_suboptimal,
    make_agent_buffer,
    pseudo_label,
)
from sdp_torchrl.feedback import FeedbackStore, QueryPool, make_teacher
from sdp_torchrl.loop._reward_training import fit_reward_model
from sdp_torchrl.rewards import BradleyTerryLoss, LearnedReward, RewardEnsemble, relabel_buffer_
from sdp_torchrl.sdp import pretrain_reward_model, start_feedback_phase
from sdp_torchrl.training import evaluate, make_collector

ENV_ID = "dmc:cartpole-swingup"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arm", choices=["sdp", "pebble"], default="sdp")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--random-steps", type=int, default=50_000)
    p.add_argument("--learning-steps", type=int, default=100_000)
    p.add_argument("--budget", type=int, default=48)
    p.add_argument("--per-session", type=int, default=8)
    p.add_argument("--feedback-every", type=int, default=5_000)
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--block", type=int, default=1_000, help="env steps before their updates")
    p.add_argument("--per-step", action="store_true", help="an update after every env step")
    p.add_argument("--leaky-output", action="store_true",
                   help="leaky-ReLU reward output after pre-training (the paper's)")
    p.add_argument("--critic-loss", choices=["l2", "smooth_l1"], default="l2",
                   help="the critics' TD loss (TorchRL SACLoss's default: smooth_l1)")
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--tiny", action="store_true", help="very small sizes (a smoke test)")
    args = p.parse_args(argv)
    if args.per_step:
        args.block = 1
    if args.tiny:
        args.random_steps, args.learning_steps, args.feedback_every = 300, 400, 100
        args.block, args.batch_size, args.budget, args.per_session = 50, 16, 4, 2
        args.eval_every, args.eval_episodes = 200, 1
    return args


def run(args: argparse.Namespace) -> dict:
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    sdp = args.arm == "sdp"
    env = make_env(ENV_ID, seed=args.seed)
    eval_env = make_env(ENV_ID, seed=args.seed + 10_000)
    obs_dim, act_dim = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    r_min = env.task.r_min
    sac_cfg = sac_preset(ENV_ID, "preference", "cpu").override(batch_size=args.batch_size,
                                                               critic_loss=args.critic_loss)
    if args.tiny:
        sac_cfg = sac_cfg.override(hidden_sizes=(16, 16))
    model = RewardEnsemble(obs_dim, act_dim, num_members=3,
                           hidden_sizes=(16,) if args.tiny else (128,) * 4,
                           output_activation="tanh")

    # -- the 50k random transitions: SDP's D_sub, the baseline's seed steps.
    prior = collect_suboptimal(env, args.random_steps, seed=args.seed, progress=False)
    segment = 10 if args.tiny else 50
    pool = QueryPool(100 * env.task.episode_length, segment_length=segment, seed=args.seed)
    buffer = make_agent_buffer(args.random_steps + args.learning_steps, sac_cfg.batch_size)
    if sdp:
        pretrain_reward_model(model, prior, r_min, max_epochs=20, target_mse=1e-4,
                              seed=args.seed, progress=False)
    start_feedback_phase(model, "leaky_relu" if args.leaky_output else "tanh")
    rows = pseudo_label(prior, r_min).data.clone()
    if sdp:
        buffer.prefill(rows)
    else:
        buffer.extend(rows)  # online rows to the buffer: the baseline has no prior data
        pool.extend(rows)
    relabel_buffer_(buffer, model)
    env.append_transform(LearnedReward(model))
    agent = SACAgent(sac_cfg, obs_dim, env.action_spec, reward_key="learned_reward")

    teacher = make_teacher("oracle", segment_length=segment, seed=args.seed)
    store = FeedbackStore(Path(tempfile.mkdtemp(prefix="minimal_loop_")) / "feedback")
    loss = BradleyTerryLoss(model, member_batches=True)
    optim = torch.optim.Adam(model.parameters(), lr=3e-4)
    gen = torch.Generator().manual_seed(args.seed)
    first_session = 5_000 if sdp else 1_000
    if args.tiny:
        first_session = 100
    curve: list[tuple[int, float]] = []
    step, sessions, start = 0, 0, time.time()
    # Online trajectory ids continue after the random data's, so no pool segment joins two.
    offset = int(rows.get(TRAJ_KEY).max()) + 1

    def shift_ids(td):
        return td.set(TRAJ_KEY, td.get(TRAJ_KEY) + offset)

    collector = make_collector(env, agent.actor, frames_per_batch=args.block,
                               total_frames=args.learning_steps, postproc=shift_ids)
    for batch in collector:
        batch = batch.reshape(-1).exclude("loc", "scale")
        batch.set(PRIOR_KEY, torch.zeros(*batch.batch_size, 1, dtype=torch.bool))
        buffer.extend(batch)
        pool.extend(batch)
        step += batch.numel()
        # PEBBLE makes no agent update before its first session; SDP updates from step 0.
        if sdp or sessions:
            for _ in range(batch.numel()):
                agent.update(buffer.sample())
        due = first_session if not sessions else first_session + sessions * args.feedback_every
        if step >= due and store.num_labels() < args.budget:
            sessions += 1
            queries = pool.sample_pairs(args.per_session)
            ids = store.add_queries(queries, env_step=step, session=sessions, kind="preference")
            store.record_batch(ids, teacher.answer(queries), teacher=teacher.name,
                               time_taken_s=0.0)
            fit_reward_model(loss, optim, store.training_set("preference"), max_epochs=50,
                             stop_accuracy=0.97, generator=gen)
            relabel_buffer_(buffer, model)
        if step % args.eval_every == 0:
            score = evaluate(eval_env, agent.actor, args.eval_episodes)[0]["eval/score"]
            curve.append((args.random_steps + step, float(score)))
            print(f"[minimal {args.arm} seed {args.seed}] learning step {step}: {score:.1f} "
                  f"({store.num_labels()} labels, {time.time() - start:.0f} s)", flush=True)
    collector.shutdown()
    result = {"arm": args.arm, "seed": args.seed, "steps": [s for s, _ in curve],
              "scores": [v for _, v in curve], "final": curve[-1][1] if curve else None,
              "labels": store.num_labels(), "wall_time_s": time.time() - start,
              "command": "python experiments/diagnostics/minimal_loop.py " + shlex.join(sys.argv[1:])}
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    run(parse_args())
