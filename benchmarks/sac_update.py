"""``SACAgent.update`` against a SAC update written in plain PyTorch, same sizes, same process.

    python benchmarks/sac_update.py --updates 200 --repeats 5

The anchor is written here, from nothing of the library or TorchRL: a tanh-Gaussian actor
with TorchRL's biased-softplus std (the cpu preset's), two ``nn.Sequential`` critics with
their targets, a learned temperature, fused Adam, the targets moved after every update
(``torch._foreach_lerp_``), one backward on the sum of the three losses. Both sides take
the same pre-sampled batches (sampling excluded from both) and alternate (plain, ours,
plain, ours, ...) so they see the same machine state; each repeat times ``--updates``
updates. Runs at 1 and 2 torch threads and writes ``results/speed/throughput_update.{md,json}``
with the ratios and the command.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import shlex
import statistics
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.data import make_agent_buffer

ROOT = Path(__file__).resolve().parents[1]


def mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class PlainSAC:
    """SAC v2 in plain PyTorch: the anchor of the comparison."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], lr: float,
                 gamma: float, tau: float, init_temperature: float) -> None:
        self.actor = mlp([obs_dim, *hidden, 2 * act_dim])
        self.critics = nn.ModuleList(mlp([obs_dim + act_dim, *hidden, 1]) for _ in range(2))
        self.targets = copy.deepcopy(self.critics).requires_grad_(False)
        self.log_alpha = torch.tensor(math.log(init_temperature), requires_grad=True)
        self.target_entropy = -float(act_dim)
        self.gamma, self.tau = gamma, tau
        self.optims = [torch.optim.Adam(self.actor.parameters(), lr=lr, fused=True),
                       torch.optim.Adam(self.critics.parameters(), lr=lr, fused=True),
                       torch.optim.Adam([self.log_alpha], lr=lr, fused=True)]

    def _policy(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, raw = self.actor(obs).chunk(2, -1)
        bias = math.log(math.expm1(1.0))  # biased softplus: std 1 at a zero output
        scale = F.softplus(raw + bias).clamp_min(1e-4)
        x = loc + scale * torch.randn_like(loc)
        log_prob = torch.distributions.Normal(loc, scale).log_prob(x)
        log_prob = log_prob - 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))
        return torch.tanh(x), log_prob.sum(-1)

    def update(self, obs, action, reward, next_obs, terminated) -> None:
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            next_action, next_log_prob = self._policy(next_obs)
            nxt = torch.cat([next_obs, next_action], -1)
            next_q = torch.min(*(t(nxt).squeeze(-1) for t in self.targets))
            target = reward + self.gamma * (~terminated) * (next_q - alpha * next_log_prob)
        sa = torch.cat([obs, action], -1)
        loss_q = sum(F.mse_loss(q(sa).squeeze(-1), target) for q in self.critics)
        new_action, log_prob = self._policy(obs)
        for p in self.critics.parameters():
            p.requires_grad_(False)
        new_sa = torch.cat([obs, new_action], -1)
        q_pi = torch.min(*(q(new_sa).squeeze(-1) for q in self.critics))
        for p in self.critics.parameters():
            p.requires_grad_(True)
        loss_actor = (alpha * log_prob - q_pi).mean()
        loss_alpha = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        for opt in self.optims:
            opt.zero_grad(set_to_none=True)
        (loss_q + loss_actor + loss_alpha).backward()
        for opt in self.optims:
            opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(list(self.targets.parameters()), list(self.critics.parameters()),
                                 self.tau)


def measure(threads: int, updates: int, repeats: int, seed: int = 0) -> dict:
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    env_id = "dmc:cartpole-swingup"
    cfg = sac_preset(env_id, "preference", "cpu")
    env = make_env(env_id, seed=seed)
    obs_dim, act_dim = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    ours = SACAgent(cfg, obs_dim, env.action_spec)
    plain = PlainSAC(obs_dim, act_dim, cfg.hidden_sizes, cfg.critic_lr, cfg.gamma, cfg.tau,
                     cfg.init_temperature)
    with torch.no_grad():
        rows = env.rollout(2000, ours.actor, break_when_any_done=False).reshape(-1)
    buffer = make_agent_buffer(len(rows), cfg.batch_size)
    buffer.extend(rows.exclude("loc", "scale"))
    rates: dict[str, list[float]] = {"plain": [], "ours": []}
    for _ in range(repeats):
        batches = [buffer.sample() for _ in range(updates)]
        tensors = [(b["observation"], b["action"], b["next", "reward"].squeeze(-1),
                    b["next", "observation"], b["next", "terminated"].squeeze(-1))
                   for b in batches]
        start = time.perf_counter()
        for t in tensors:
            plain.update(*t)
        rates["plain"].append(updates / (time.perf_counter() - start))
        start = time.perf_counter()
        for b in batches:
            ours.update(b)
        rates["ours"].append(updates / (time.perf_counter() - start))
    ratio = statistics.median(rates["ours"]) / statistics.median(rates["plain"])
    return {"threads": threads, "updates_per_s": rates, "median_ratio": ratio,
            "hidden": list(cfg.hidden_sizes), "batch": cfg.batch_size}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "speed" / "throughput_update")
    args = parser.parse_args(argv)
    command = "python benchmarks/sac_update.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    runs = [measure(t, args.updates, args.repeats) for t in args.threads]
    result = {"command": command, "date": time.strftime("%Y-%m-%d %H:%M"), "runs": runs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    first = runs[0]
    lines = ["# `SACAgent.update` against a plain-PyTorch SAC update", "",
             f"Command: `{command}` ({result['date']}, 2-core machine).", "",
             f"`dmc:cartpole-swingup`, cpu preset ({len(first['hidden'])}x{first['hidden'][0]}, "
             f"batch {first['batch']}); {args.updates} updates per repeat on pre-sampled "
             "batches, the two alternating. Target: ours >= 100% of plain.", "",
             "| threads | plain (updates/s, median) | ours (updates/s, median) | ours / plain |",
             "|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['threads']} | {statistics.median(r['updates_per_s']['plain']):.1f} | "
                     f"{statistics.median(r['updates_per_s']['ours']):.1f} | "
                     f"{r['median_ratio']:.1%} |")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    main()
