"""Five seeds' SAC updates stacked into one vmapped update, against five separate updates.

    python benchmarks/stacked_seeds.py --seeds 5 --updates 100 --repeats 5

One torch thread, the cpu preset's SAC (2x256, batch 256, cartpole-swingup's sizes). Both
sides take the same kind of step: SACLoss's three losses, one backward on their sum, fused
Adam, the targets moved after every update.

- **separate**: ``--seeds`` :class:`~sdp_torchrl.agents.SACAgent` objects, one
  ``update`` each per step (what ``--seeds`` processes or a loop over agents do);
- **stacked**: the same networks' parameters stacked with
  ``torch.func.stack_module_state`` and the loss of one seed ``vmap``-ed over the seeds
  (``torch.func.grad`` inside, ``randomness="different"``: each seed draws its own noise),
  one fused Adam over the stacked tensors (Adam is elementwise, so it is each seed's own),
  one ``torch._foreach_lerp_`` for every seed's targets.

Alternating (separate, stacked, separate, ...) so both see the same machine state. Writes
``results/speed/stacked_seeds.{md,json}``: the median ratio (separate time / stacked time; above
1 means stacking is faster), min and max over the repeats, and the command.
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
from torch.func import functional_call, grad, stack_module_state, vmap

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.agents._plain_sac import critics, tanh_normal_rsample

ROOT = Path(__file__).resolve().parents[1]


def _stacked_critic_layers(q: dict[str, torch.Tensor], depth: int):
    """[(weight [2, out, in], bias [2, out]), ...] of one seed's two critics."""
    return [(q[f"module.{2 * i}.weight"], q[f"module.{2 * i}.bias"]) for i in range(depth)]


class StackedSAC:
    """``n`` agents' SAC updates as one vmapped step over their stacked parameters."""

    def __init__(self, agents: list[SACAgent]) -> None:
        first = agents[0]
        self.cfg, self.template = first.cfg, first._actor_net
        self.depth = len(first.cfg.hidden_sizes) + 1
        self.actor, _ = stack_module_state([a._actor_net for a in agents])
        # Each agent's critic params are a TensorDict [2, ...]: stack them to [n, 2, ...].
        def flat(td):
            return dict(td.flatten_keys(".").items())
        self.q = {k: torch.stack([flat(a.loss.qvalue_network_params)[k].detach() for a in agents])
                  .clone().requires_grad_(True) for k in flat(first.loss.qvalue_network_params)}
        self.target = {k: torch.stack([flat(a.loss.target_qvalue_network_params)[k].detach()
                                       for a in agents]).clone() for k in self.q}
        self.log_alpha = torch.stack([a.loss.log_alpha.detach() for a in agents]).clone(
        ).requires_grad_(True)
        self.target_entropy = float(first.loss.target_entropy)
        self.leaves = [*self.actor.values(), *self.q.values(), self.log_alpha]
        self.optim = torch.optim.Adam(self.leaves, lr=self.cfg.critic_lr, fused=True)
        self.step_grads = vmap(grad(self._loss, argnums=(0, 1, 2)), randomness="different")

    def _loss(self, actor, q, log_alpha, target, obs, act, rew, next_obs, live):
        def policy(x):
            return functional_call(self.template, actor, (x,))
        gamma = self.cfg.gamma
        layers = _stacked_critic_layers(q, self.depth)
        alpha = log_alpha.detach().exp()
        with torch.no_grad():
            loc, scale = policy(next_obs)
            next_action, next_log_prob = tanh_normal_rsample(loc, scale, None, None)
            next_q = critics(_stacked_critic_layers(target, self.depth),
                             torch.cat([next_obs, next_action], -1))
            value = (next_q - alpha * next_log_prob).min(0).values
            y = rew + gamma * live * value
        qv = critics(layers, torch.cat([obs, act], -1))
        loss_q = ((qv - y) ** 2).sum(0).mean()
        loc, scale = policy(obs)
        new_action, log_prob = tanh_normal_rsample(loc, scale, None, None)
        q_pi = critics(layers, torch.cat([obs, new_action], -1), detach=True).min(0).values
        loss_actor = (alpha * log_prob - q_pi).mean()
        loss_alpha = (-log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return loss_q + loss_actor + loss_alpha

    def update(self, batch) -> None:
        """One step of every seed; ``batch`` holds each seed's own batch, ``[n, B]``."""
        nxt = batch["next"]
        g_actor, g_q, g_alpha = self.step_grads(
            dict(self.actor), self.q, self.log_alpha, self.target, batch["observation"],
            batch["action"], nxt["learned_reward"].squeeze(-1),
            nxt["observation"], (~nxt["terminated"]).squeeze(-1).float())
        for k, v in self.actor.items():
            v.grad = g_actor[k]
        for k, v in self.q.items():
            v.grad = g_q[k]
        self.log_alpha.grad = g_alpha
        self.optim.step()
        with torch.no_grad():
            torch._foreach_lerp_(list(self.target.values()), list(self.q.values()), self.cfg.tau)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--updates", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "stacked_seeds")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    command = "python benchmarks/stacked_seeds.py " + shlex.join(sys.argv[1:] if argv is None
                                                                  else argv)
    env = make_env("dmc:cartpole-swingup", seed=0)
    cfg = sac_preset("dmc:cartpole-swingup", "preference", "cpu").override(
        batch_size=args.batch_size)
    with torch.no_grad():
        data = env.rollout(2000, break_when_any_done=False).reshape(-1)
    data["next", "learned_reward"] = data["next", "reward"]
    obs_dim = data["observation"].shape[-1]
    agents = []
    for seed in range(args.seeds):
        torch.manual_seed(seed)
        agents.append(SACAgent(cfg, obs_dim, env.action_spec, reward_key="learned_reward"))
    stacked = StackedSAC(agents)
    batches = [torch.stack([data[torch.randint(len(data), (cfg.batch_size,))]
                            for _ in range(args.seeds)]) for _ in range(8)]

    def separate():
        for i in range(args.updates):
            batch = batches[i % len(batches)]
            for s, agent in enumerate(agents):
                agent.update(batch[s])

    def together():
        for i in range(args.updates):
            stacked.update(batches[i % len(batches)])

    for run in (separate, together):  # warm-up
        run()
    ratios, times = [], {"separate": [], "stacked": []}
    for _ in range(args.repeats):
        start = time.perf_counter()
        separate()
        a = time.perf_counter() - start
        start = time.perf_counter()
        together()
        b = time.perf_counter() - start
        times["separate"].append(a)
        times["stacked"].append(b)
        ratios.append(a / b)
        print(f"separate {a:.2f} s, stacked {b:.2f} s: {a / b:.2f}x", flush=True)
    result = {"command": command, "seeds": args.seeds, "updates": args.updates,
              "ratios": ratios, "median": statistics.median(ratios), "min": min(ratios),
              "max": max(ratios),
              "separate_ms_per_step": 1e3 * statistics.median(times["separate"]) / args.updates,
              "stacked_ms_per_step": 1e3 * statistics.median(times["stacked"]) / args.updates}
    text = "\n".join([
        "# Stacked seeds: one vmapped SAC update against separate ones", "",
        f"Command: `{command}` ({time.strftime('%Y-%m-%d %H:%M')}, one torch thread, torch "
        f"{torch.__version__}). cpu preset SAC (2x256), batch {cfg.batch_size}, "
        f"{args.seeds} seeds; the ratio is separate time / stacked time over {args.updates} "
        f"steps of every seed, {args.repeats} alternating repeats.", "",
        "| median | min | max | separate, ms per step of all seeds | stacked, ms per step |",
        "|---|---|---|---|---|",
        f"| {result['median']:.2f}x | {result['min']:.2f}x | {result['max']:.2f}x | "
        f"{result['separate_ms_per_step']:.1f} | {result['stacked_ms_per_step']:.1f} |"]) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    args.out.with_suffix(".md").write_text(text)
    print(text)
    return result


if __name__ == "__main__":
    main()
