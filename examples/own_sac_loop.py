"""Your own TorchRL SAC loop on a learned reward, with SDP pre-training and preference rounds.

No recipe code: the library's pieces are used directly. On ``dmc:cartpole-swingup``:

1. collect random (sub-optimal) transitions, pseudo-label them ``r_min`` and pre-train the
   ``RewardEnsemble`` on them (SDP phase 1);
2. prefill the agent's replay buffer with the same transitions (SDP phase 2) and add a
   ``LearnedReward`` transform to the env, so every step carries r̂(s, a);
3. run SAC from a ``Collector`` on ``("next", "learned_reward")``; every ``--feedback-every``
   steps, label ``--queries`` pairs of 50-step segments of recent online data with a
   scripted oracle (the true return decides), train the model with ``BradleyTerryLoss``,
   and relabel the whole buffer with ``relabel_buffer_``;
4. evaluate the deterministic policy on the TRUE reward.

Run it from the repository root, after ``make setup``::

    .venv/bin/python examples/own_sac_loop.py                   # 20k steps: ~10 min on 2 CPU cores
    .venv/bin/python examples/own_sac_loop.py --tiny --threads 1   # a smoke run of seconds

Options: ``--steps``, ``--feedback-every``, ``--queries``, ``--prior``, ``--pool``,
``--reward-epochs``, ``--eval-episodes``, ``--seed``, ``--threads`` (``--help`` lists them).

It prints one line for pre-training, one per preference round
(``round 1 @ step 2000: 20 labels, BT loss 0.612, accuracy 0.70, relabelled 12000 rows``),
and last ``final: eval/return=<mean true return> over <n> episodes, <k> preference labels``.
"""

from __future__ import annotations

import argparse

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SliceSampler

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig
from sdp_torchrl.data import TRAJ_KEY, collect_suboptimal, make_agent_buffer, pseudo_label
from sdp_torchrl.rewards import BradleyTerryLoss, LearnedReward, RewardEnsemble, relabel_buffer_
from sdp_torchrl.sdp import pretrain_reward_model, start_feedback_phase
from sdp_torchrl.training import evaluate

ENV_ID = "dmc:cartpole-swingup"
SEGMENT = 50  # steps per queried segment (PEBBLE's default)


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description="Own SAC loop with SDP and a scripted teacher.")
    p.add_argument("--steps", type=int, default=20_000, help="env steps of SAC")
    p.add_argument("--feedback-every", type=int, default=2_000, help="env steps between rounds")
    p.add_argument("--queries", type=int, default=20, help="preference pairs per round")
    p.add_argument("--prior", type=int, default=10_000, help="random transitions for SDP")
    p.add_argument("--pool", type=int, default=10_000, help="recent online steps queried")
    p.add_argument("--reward-epochs", type=int, default=20, help="BT passes per round")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes of the final eval")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--tiny", action="store_true", help="very small sizes (a smoke test)")
    args = p.parse_args()
    if args.tiny:
        args.steps, args.feedback_every, args.queries, args.prior = 300, 150, 8, 500
        args.pool, args.reward_epochs, args.eval_episodes = 300, 2, 1
    return args


def oracle_labels(seg0: TensorDict, seg1: TensorDict) -> torch.Tensor:
    """A scripted teacher: the segment with the larger TRUE return wins, 0.5 on ties."""
    r0, r1 = seg0["next", "reward"].sum((1, 2)), seg1["next", "reward"].sum((1, 2))
    return torch.where(r1 > r0, 1.0, 0.0).masked_fill(r1 == r0, 0.5)


def train_reward(model, loss_fn, optim, feedback: TensorDict, epochs: int) -> TensorDict:
    """A few passes of Bradley-Terry over ALL labels so far, as PEBBLE retrains each round."""
    for _ in range(epochs):
        for idx in torch.randperm(len(feedback)).split(128):
            out = loss_fn(feedback[idx])
            optim.zero_grad(set_to_none=True)
            out["loss_reward"].backward()
            optim.step()
    with torch.no_grad():
        return loss_fn(feedback)


def main() -> None:
    args = parse_args()
    if args.threads > 0:  # small nets: on a busy machine one thread beats two contending
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    env = make_env(ENV_ID, seed=args.seed)
    eval_env = make_env(ENV_ID, seed=args.seed + 10_000)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]

    # -- SDP phase 1: random transitions, all labelled r_min, pre-train r̂ towards it.
    prior = pseudo_label(collect_suboptimal(ENV_ID, args.prior, seed=args.seed, progress=False),
                         env.task.r_min)
    model = RewardEnsemble(obs_dim, act_dim)
    pre = pretrain_reward_model(model, prior, env.task.r_min, progress=False,
                                max_epochs=2 if args.tiny else 50, seed=args.seed)
    # The paper's table: tanh while pre-training, leaky ReLU for cartpole's feedback phase.
    start_feedback_phase(model, "leaky_relu")
    print(f"pre-trained r̂ on {len(prior)} random transitions: "
          f"MSE to r_min {pre['reward_model/pretrain_mse']:.1e} "
          f"in {pre['reward_model/pretrain_epochs']} epochs", flush=True)

    # -- SDP phase 2: the agent's buffer starts with the same data, labelled by r̂.
    cfg = SACConfig(hidden_sizes=(64, 64) if args.tiny else (256, 256),
                    batch_size=64 if args.tiny else 128,
                    actor_lr=3e-4, critic_lr=3e-4, alpha_lr=3e-4)
    agent = SACAgent(cfg, obs_dim, env.action_spec, reward_key="learned_reward")
    buffer = make_agent_buffer(len(prior) + args.steps, cfg.batch_size, prefill=prior)
    relabel_buffer_(buffer, model)
    # Online steps get r̂ at step time, so they carry the same fields as the prior rows.
    env.append_transform(LearnedReward(model))

    # The query pool: the last --pool online steps only (SDP never queries the prior data);
    # SliceSampler draws contiguous segments that never cross an episode boundary.
    pool = TensorDictReplayBuffer(
        storage=LazyTensorStorage(args.pool),
        sampler=SliceSampler(slice_len=SEGMENT, traj_key=TRAJ_KEY, strict_length=True))
    bt_loss = BradleyTerryLoss(model)
    reward_optim = torch.optim.Adam(model.parameters(), lr=3e-4)
    feedback: TensorDict | None = None

    collector = Collector(env, agent.actor, frames_per_batch=10, total_frames=args.steps)
    steps, rounds = 0, 0
    for batch in collector:
        # -- collect: the actor's distribution parameters are not part of a transition.
        batch = batch.reshape(-1).exclude("loc", "scale")
        buffer.extend(batch)
        pool.extend(batch)
        steps += batch.numel()

        # -- train the agent on the learned reward: one SAC update per env step. Updates
        # start at once, since the buffer already holds the prior data.
        for _ in range(batch.numel()):
            agent.update(buffer.sample())

        if steps // args.feedback_every > rounds and len(pool) >= SEGMENT:
            rounds += 1
            # -- gather feedback: pairs of segments from recent online data, oracle labels.
            segs = pool.sample(2 * args.queries * SEGMENT).reshape(2 * args.queries, SEGMENT)
            seg0, seg1 = segs[: args.queries], segs[args.queries:]
            queries = TensorDict(segment_0=seg0.select("observation", "action"),
                                 segment_1=seg1.select("observation", "action"),
                                 label=oracle_labels(seg0, seg1), batch_size=[args.queries])
            feedback = queries if feedback is None else torch.cat([feedback, queries])
            # -- train the reward model, then relabel every stored row (prior rows too,
            # as the paper's relabelling appendix does): r̂ has changed under them.
            out = train_reward(model, bt_loss, reward_optim, feedback, args.reward_epochs)
            rows = relabel_buffer_(buffer, model)
            print(f"round {rounds} @ step {steps}: {len(feedback)} labels, "
                  f"BT loss {float(out['loss_reward']):.3f}, "
                  f"accuracy {float(out['accuracy']):.2f}, relabelled {rows} rows", flush=True)
    collector.shutdown()

    # -- evaluate: deterministic actions, TRUE reward (never r̂).
    metrics, _ = evaluate(eval_env, agent.actor, args.eval_episodes)
    labels = 0 if feedback is None else len(feedback)
    print(f"final: eval/return={metrics['eval/return']:.1f} over {args.eval_episodes} "
          f"episodes, {labels} preference labels", flush=True)


if __name__ == "__main__":
    main()
