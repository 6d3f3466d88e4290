"""The stacked-seeds benchmark's vmapped update computes each seed's own SAC gradients."""

import runpy
import sys
from pathlib import Path

import torch
from torch.func import grad, vmap

ROOT = Path(__file__).resolve().parents[2]


def test_the_vmapped_loss_gives_each_seed_the_gradients_of_its_own_sac_loss():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        bench = runpy.run_path(str(ROOT / "benchmarks" / "stacked_seeds.py"), run_name="stacked")
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    from sdp_torchrl import make_env
    from sdp_torchrl.agents import SACAgent, sac_preset
    from sdp_torchrl.agents._plain_sac import sac_losses

    env = make_env("dmc:cartpole-swingup", seed=0)
    cfg = sac_preset("dmc:cartpole-swingup", "preference", "cpu").override(hidden_sizes=(32, 32))
    with torch.no_grad():
        data = env.rollout(64, break_when_any_done=False).reshape(-1)
    data["next", "learned_reward"] = torch.randn_like(data["next", "reward"])
    agents = []
    for seed in range(2):
        torch.manual_seed(seed)
        agents.append(SACAgent(cfg, 5, env.action_spec, reward_key="learned_reward"))
    stacked = bench["StackedSAC"](agents)
    nxt = data["next"]
    args = (data["observation"], data["action"], nxt["learned_reward"].squeeze(-1),
            nxt["observation"], (~nxt["terminated"]).squeeze(-1).float())
    # randomness="same": every seed draws the noise a direct call would, so the two agree.
    torch.manual_seed(7)
    g_actor, g_q, g_alpha = vmap(grad(stacked._loss, argnums=(0, 1, 2)), randomness="same",
                                 in_dims=(0, 0, 0, 0, None, None, None, None, None))(
        dict(stacked.actor), stacked.q, stacked.log_alpha, stacked.target, *args)
    for s, agent in enumerate(agents):
        torch.manual_seed(7)
        out = sac_losses(agent._actor_net, agent.loss.qvalue_network_params,
                         agent.loss.target_qvalue_network_params, agent.loss.log_alpha, data,
                         reward_key="learned_reward", gamma=cfg.gamma,
                         target_entropy=agent.loss.target_entropy)
        total = out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]
        q_leaves = agent.loss.qvalue_network_params.flatten_keys(".")
        names = list(q_leaves.keys())
        actor = dict(agent._actor_net.named_parameters())
        grads = torch.autograd.grad(total, [q_leaves[k] for k in names]
                                    + [agent.loss.log_alpha] + list(actor.values()))
        for k, g in zip(names, grads[:len(names)], strict=True):
            torch.testing.assert_close(g_q[k][s], g, rtol=1e-4, atol=1e-6)
        torch.testing.assert_close(g_alpha[s], grads[len(names)], rtol=1e-4, atol=1e-6)
        for k, g in zip(actor, grads[len(names) + 1:], strict=True):
            torch.testing.assert_close(g_actor[k][s], g, rtol=1e-4, atol=1e-6)
