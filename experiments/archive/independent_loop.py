"""PEBBLE and SDP + PEBBLE written from TorchRL and torch alone: no ``sdp_torchrl`` import.

    python experiments/diagnostics/independent_loop.py --arm sdp --seed 0      # 50k random + 100k learning
    python experiments/diagnostics/independent_loop.py --arm pebble --seed 0
    python experiments/diagnostics/independent_loop.py --tiny                  # a smoke run of seconds

The reference of issue "The paper's effect, shown": the loop that issue describes (an
independent PEBBLE-style loop that showed SDP + PEBBLE 554 +- 26 against PEBBLE 159 +- 13 on
cartpole-swingup), rebuilt here from its description with nothing of the library, so
that ``experiments/diagnostics/minimal_loop.py`` (the same schedule from the library's pieces) can be
compared with it piece by piece. Its parts:

- TorchRL ``DMControlEnv`` cartpole-swingup, observations concatenated, float32;
- SAC on TorchRL ``SACLoss`` with its defaults (TD loss smooth-L1 unless ``--critic-loss``),
  2x256 ReLU MLPs, ``NormalParamExtractor("biased_softplus_1.0")`` + ``TanhNormal``,
  temperature 0.1 learned, target entropy ``auto``, gamma 0.99, ``SoftUpdate(eps=0.995)``
  after every update, Adam 3e-4 (actor; critics + temperature), batch 256, blocks of 1000
  env steps then 1000 updates;
- reward ensemble: 3 members, 4x128 LeakyReLU, tanh output, one Adam 3e-4;
- 50k random transitions in both arms' agent buffers; SDP pre-trains r-hat to r_min = 0 by
  MSE (batch 128, at most 20 epochs, stop below 1e-4); the baseline's also enter its pool;
- the whole buffer relabelled after every reward update; 8 queries every 5000 steps up to 48
  oracle labels (the larger true segment return wins), 50-step segments drawn uniformly
  from the last 100 pool episodes; Bradley-Terry training up to 50 epochs, stop above 0.97;
- SDP: agent updates from step 0, first session after 5000 learning steps; PEBBLE: first
  session after 1000 steps, no agent update before it; no exploration phase, no critic
  reset; evaluation every 10k learning steps, 5 deterministic episodes.

It writes ``--out`` (JSON: the curve, the final return, the command) and prints one line per
evaluation.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import CatTensors, DMControlEnv, DoubleToFloat, TransformedEnv
from torchrl.envs.utils import ExplorationType, RandomPolicy, set_exploration_type
from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

EPISODE = 1000  # cartpole-swingup's fixed episode length


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arm", choices=["sdp", "pebble"], default="sdp")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--random-steps", type=int, default=50_000)
    p.add_argument("--learning-steps", type=int, default=100_000)
    p.add_argument("--critic-loss", choices=["l2", "smooth_l1"], default="smooth_l1")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--tiny", action="store_true", help="very small sizes (a smoke test)")
    return p.parse_args(argv)


def make_cartpole(seed: int) -> TransformedEnv:
    env = TransformedEnv(DMControlEnv("cartpole", "swingup"))
    env.append_transform(CatTensors(in_keys=["position", "velocity"], out_key="observation"))
    env.append_transform(DoubleToFloat())
    env.set_seed(seed)
    return env


class Ensemble(nn.Module):
    """Members as a ModuleList; ``forward`` returns ``[M, *batch]``."""

    def __init__(self, in_dim: int, members: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        def member():
            layers, d = [], in_dim
            for h in hidden:
                layers += [nn.Linear(d, h), nn.LeakyReLU()]
                d = h
            return nn.Sequential(*layers, nn.Linear(d, 1), nn.Tanh())
        self.members = nn.ModuleList(member() for _ in range(members))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], -1)
        return torch.stack([m(x).squeeze(-1) for m in self.members])


def build_sac(obs_dim: int, env, hidden: int, critic_loss: str):
    spec = env.action_spec
    actor_net = nn.Sequential(MLP(in_features=obs_dim, out_features=2 * spec.shape[-1],
                                  num_cells=[hidden, hidden], activation_class=nn.ReLU),
                              NormalParamExtractor(scale_mapping="biased_softplus_1.0"))
    actor = ProbabilisticActor(TensorDictModule(actor_net, ["observation"], ["loc", "scale"]),
                               in_keys=["loc", "scale"], spec=spec,
                               distribution_class=TanhNormal,
                               distribution_kwargs={"low": spec.space.low,
                                                    "high": spec.space.high})
    qnet = MLP(in_features=obs_dim + spec.shape[-1], out_features=1,
               num_cells=[hidden, hidden], activation_class=nn.ReLU)
    qvalue = ValueOperator(qnet, in_keys=["observation", "action"])
    with torch.no_grad():
        fake = env.fake_tensordict()
        actor(fake)
        qvalue(fake)
    loss = SACLoss(actor, qvalue, num_qvalue_nets=2, loss_function=critic_loss,
                   alpha_init=0.1, action_spec=spec, delay_qvalue=True)
    loss.make_value_estimator(gamma=0.99)
    loss.set_keys(reward="r_hat")
    updater = SoftUpdate(loss, eps=0.995)
    actor_opt = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=3e-4)
    critic_opt = torch.optim.Adam([*loss.qvalue_network_params.values(True, True),
                                   loss.log_alpha], lr=3e-4)
    return actor, loss, updater, actor_opt, critic_opt


def run(args: argparse.Namespace) -> dict:
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    sdp = args.arm == "sdp"
    tiny = args.tiny
    # Blocks of whole episodes, so each block is one pool episode.
    random_steps = EPISODE if tiny else args.random_steps
    learning = 2 * EPISODE if tiny else args.learning_steps
    block, batch_size, seg_len = (EPISODE, 32, 50) if tiny else (EPISODE, 256, 50)
    budget, per_session, every = (4, 2, 1000) if tiny else (48, 8, 5000)
    eval_every, eval_episodes = (2000, 1) if tiny else (10_000, 5)

    env, eval_env = make_cartpole(args.seed), make_cartpole(args.seed + 10_000)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    actor, sac, updater, actor_opt, critic_opt = build_sac(obs_dim, env, 32 if tiny else 256,
                                                           args.critic_loss)
    model = Ensemble(obs_dim + act_dim, 3, (16,) if tiny else (128,) * 4)
    model_opt = torch.optim.Adam(model.parameters(), lr=3e-4)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(random_steps + learning),
                                    batch_size=batch_size)
    pool: list[TensorDict] = []  # whole episodes: observation, action, reward

    def r_hat(obs, act):
        with torch.no_grad():
            return model(obs, act).mean(0).unsqueeze(-1)

    def relabel():
        data = buffer.storage._storage  # a benchmark's own buffer: rewrite it whole
        n = len(buffer)
        for s in range(0, n, 8192):
            e = min(s + 8192, n)
            data["next", "r_hat"][s:e] = r_hat(data["observation"][s:e], data["action"][s:e])

    def keep(rows: TensorDict, to_pool: bool) -> None:
        rows = rows.select("observation", "action", ("next", "observation"),
                           ("next", "reward"), ("next", "done"), ("next", "terminated"))
        rows.set(("next", "r_hat"), r_hat(rows["observation"], rows["action"]))
        buffer.extend(rows)
        if to_pool:
            for ep in rows.split(EPISODE):
                pool.append(TensorDict(observation=ep["observation"], action=ep["action"],
                                       reward=ep["next", "reward"].squeeze(-1),
                                       batch_size=ep.batch_size))
            del pool[:-100]

    # -- 50k random transitions, blocks of whole episodes.
    random_collector = Collector(env, RandomPolicy(env.action_spec), frames_per_batch=EPISODE,
                                 total_frames=random_steps)
    prior = torch.cat([b.reshape(-1) for b in random_collector])
    random_collector.shutdown()
    if sdp:  # per-transition MSE to r_min = 0
        n = prior.shape[0]
        for _epoch in range(20):
            order, total = torch.randperm(n), 0.0
            for s in range(0, n, 128):
                idx = order[s:s + 128]
                pred = model(prior["observation"][idx], prior["action"][idx])
                mse = pred.pow(2).mean()
                model_opt.zero_grad()
                mse.backward()
                model_opt.step()
                total += float(mse.detach()) * len(idx)
            if total / n < 1e-4:
                break
    keep(prior, to_pool=not sdp)

    labels: list[TensorDict] = []

    def session() -> None:
        gen_idx = torch.randint(len(pool), (2 * per_session,))
        segs = []
        for i in gen_idx.tolist():
            ep = pool[i]
            start = int(torch.randint(EPISODE - seg_len + 1, ()))
            segs.append(ep[start:start + seg_len])
        s0, s1 = torch.stack(segs[:per_session]), torch.stack(segs[per_session:])
        y = (s1["reward"].sum(-1) > s0["reward"].sum(-1)).float()
        labels.append(TensorDict(o0=s0["observation"], a0=s0["action"], o1=s1["observation"],
                                 a1=s1["action"], y=y, batch_size=[per_session]))
        data = torch.cat(labels)
        for _epoch in range(50):
            order, correct = torch.randperm(len(data)), 0.0
            for s in range(0, len(data), 128):
                b = data[order[s:s + 128]]
                ret0 = model(b["o0"], b["a0"]).sum(-1)  # [M, B]
                ret1 = model(b["o1"], b["a1"]).sum(-1)
                logits = ret1 - ret0
                target = b["y"].expand_as(logits)
                loss = nn.functional.binary_cross_entropy_with_logits(logits, target)
                model_opt.zero_grad()
                loss.backward()
                model_opt.step()
                correct += float(((logits > 0).float() == target).float().mean()) * len(b)
            if correct / len(data) > 0.97:
                break
        relabel()

    def evaluate() -> float:
        total = 0.0
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            for _ in range(eval_episodes):
                total += float(eval_env.rollout(EPISODE, actor)["next", "reward"].sum())
        return total / eval_episodes

    collector = Collector(env, actor, frames_per_batch=block, total_frames=learning)
    first = (1000 if tiny else 5000) if sdp else 1000
    step, sessions, curve, start = 0, 0, [], time.time()
    for batch in collector:
        keep(batch.reshape(-1), to_pool=True)
        step += batch.numel()
        if sdp or sessions:
            for _ in range(batch.numel()):
                out = sac(buffer.sample())
                loss = out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]
                actor_opt.zero_grad()
                critic_opt.zero_grad()
                loss.backward()
                actor_opt.step()
                critic_opt.step()
                updater.step()
        if step >= first + sessions * every and sessions * per_session < budget:
            sessions += 1
            session()
        if step % eval_every == 0:
            score = evaluate()
            curve.append((random_steps + step, score))
            print(f"[independent {args.arm} seed {args.seed}] learning step {step}: "
                  f"{score:.1f} ({sessions * per_session} labels, {time.time() - start:.0f} s)",
                  flush=True)
    collector.shutdown()
    result = {"arm": args.arm, "seed": args.seed, "steps": [s for s, _ in curve],
              "scores": [v for _, v in curve], "final": curve[-1][1] if curve else None,
              "labels": sessions * per_session, "wall_time_s": time.time() - start,
              "command": "python experiments/diagnostics/independent_loop.py " + shlex.join(sys.argv[1:])}
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    run(parse_args())
