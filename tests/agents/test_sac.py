import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig, sac_preset

from ..conftest import requires_cuda


def _diff(a, b) -> float:
    """Total absolute difference between two parameter TensorDicts."""
    return float(sum(v.detach().abs().sum() for v in (a - b).values(True, True)))


def _agent(**kw):
    env = make_env("dmc:pendulum-swingup", seed=0)
    cfg = SACConfig(hidden_sizes=(32, 32), batch_size=16, **kw)
    return env, SACAgent(cfg, 3, env.action_spec)


def _batch(env, agent, n=64):
    with torch.no_grad():
        return env.rollout(n, agent.actor).reshape(-1).exclude("loc", "scale")


def test_update_moves_actor_and_critic():
    env, agent = _agent()
    batch = _batch(env, agent)
    actor0 = agent.loss.actor_network_params.clone()
    critic0 = agent.loss.qvalue_network_params.clone()
    metrics = agent.update(batch)
    assert {"loss_actor", "loss_qvalue", "loss_alpha", "alpha"} <= set(metrics.keys())
    assert _diff(agent.loss.actor_network_params, actor0) > 0
    assert _diff(agent.loss.qvalue_network_params, critic0) > 0


def test_target_moves_every_target_update_freq_steps():
    env, agent = _agent(target_update_freq=2)
    batch = _batch(env, agent)
    target0 = agent.loss.target_qvalue_network_params.clone()
    agent.update(batch)
    assert _diff(agent.loss.target_qvalue_network_params, target0) == 0
    agent.update(batch)
    assert _diff(agent.loss.target_qvalue_network_params, target0) > 0


def test_actor_log_std_is_bounded():
    env, agent = _agent()
    td = TensorDict({"observation": torch.randn(128, 3) * 1e3}, [128])
    agent.actor(td)
    log_std = td["scale"].log()
    assert log_std.min() >= -5.0 - 1e-5 and log_std.max() <= 2.0 + 1e-5


def test_reset_critic_reinitialises_online_and_target():
    env, agent = _agent()
    batch = _batch(env, agent)
    for _ in range(3):
        agent.update(batch)
    before = agent.loss.qvalue_network_params.clone()
    agent.reset_critic()
    after = agent.loss.qvalue_network_params
    assert _diff(after, before) > 0
    assert _diff(agent.loss.target_qvalue_network_params, after) == 0
    # The two critics stay independent draws.
    assert _diff(after[0], after[1]) > 0


def test_state_dict_round_trip():
    env, agent = _agent()
    batch = _batch(env, agent)
    agent.update(batch)
    _, other = _agent()
    other.load_state_dict(agent.state_dict())
    assert other.num_updates == 1
    assert _diff(other.loss.actor_network_params, agent.loss.actor_network_params) == 0


def test_reward_key_is_what_the_critic_reads():
    env, agent = _agent()
    batch = _batch(env, agent)
    batch["next", "learned_reward"] = torch.zeros_like(batch["next", "reward"])
    _, learned = _agent()
    learned.load_state_dict(agent.state_dict())
    learned.loss.set_keys(reward="learned_reward")
    torch.manual_seed(0)
    out_a = learned.loss(batch.clone())["loss_qvalue"]
    changed = batch.clone()
    changed["next", "reward"] = changed["next", "reward"] + 100.0
    torch.manual_seed(0)
    out_b = learned.loss(changed)["loss_qvalue"]
    assert torch.allclose(out_a, out_b)
    torch.manual_seed(0)
    oracle = agent.loss(changed)["loss_qvalue"]
    assert not torch.allclose(out_a, oracle)


# ----------------------------------------------------------------------- device placement
def _on(device):
    env = make_env("dmc:pendulum-swingup", seed=0)
    agent = SACAgent(SACConfig(hidden_sizes=(32, 32), batch_size=16), 3, env.action_spec,
                     device=device)
    with torch.no_grad():  # the env steps on the CPU; the rollout casts to the actor's device
        batch = env.rollout(32, agent.actor, auto_cast_to_device=True)
    return agent, batch.reshape(-1).exclude("loc", "scale").to(device)


def _all_tensors(agent) -> dict[str, torch.Tensor]:
    """Every tensor the agent trains or keeps: the loss's parameters and buffers (actor,
    critics, targets, log_alpha, target entropy, gamma) and each optimiser's state."""
    out = {**dict(agent.loss.named_parameters()), **dict(agent.loss.named_buffers())}
    out.update({f"actor.{n}": p for n, p in agent.actor.named_parameters()})
    for name in ("actor_optim", "critic_optim", "alpha_optim"):
        for i, state in enumerate(getattr(agent, name).state.values()):
            out.update({f"{name}.{i}.{k}": v for k, v in state.items() if torch.is_tensor(v)})
    return out


def test_every_tensor_of_the_agent_is_on_its_device(device):
    agent, batch = _on(device)
    agent.update(batch)
    tensors = _all_tensors(agent)
    assert agent.device == device
    assert "log_alpha" in tensors and "_value_estimator.gamma" in tensors
    assert any(k.startswith("alpha_optim.") for k in tensors)  # the optimisers have stepped
    wrong = {k: str(v.device) for k, v in tensors.items() if v.device != device}
    assert not wrong, wrong
    agent.reset_critic()  # fresh critics are built on the agent's device too
    for params in (agent.loss.qvalue_network_params, agent.loss.target_qvalue_network_params):
        assert {v.device for v in params.values(True, True)} == {device}


def test_a_checkpoint_resumes_in_a_fresh_agent_with_map_location(device, tmp_path):
    from sdp_torchrl.training import load_checkpoint, save_checkpoint

    agent, batch = _on(device)
    for _ in range(3):
        agent.update(batch)
    save_checkpoint(tmp_path / "state.pt", {"agent": agent.state_dict()})
    # Loaded onto the CPU (every machine has one), then copied onto the fresh agent's device.
    state = load_checkpoint(tmp_path / "state.pt")
    assert all(v.device.type == "cpu" for v in state["agent"]["loss"].values())
    fresh, _ = _on(device)
    fresh.load_state_dict(state["agent"])
    assert fresh.num_updates == 3
    assert _diff(fresh.loss.qvalue_network_params, agent.loss.qvalue_network_params) == 0
    assert all(v.device == device for v in _all_tensors(fresh).values())
    # Same weights, same optimiser moments, same draw: the next step is the same step.
    torch.manual_seed(1)
    agent.update(batch)
    torch.manual_seed(1)
    fresh.update(batch)
    assert _diff(fresh.loss.actor_network_params, agent.loss.actor_network_params) < 1e-5


@requires_cuda
def test_a_cuda_checkpoint_resumes_on_the_cpu_and_back(tmp_path):
    from sdp_torchrl.training import load_checkpoint, save_checkpoint

    gpu, batch = _on("cuda")
    gpu.update(batch)
    save_checkpoint(tmp_path / "gpu.pt", {"agent": gpu.state_dict()})
    cpu, cpu_batch = _on("cpu")
    cpu.load_state_dict(load_checkpoint(tmp_path / "gpu.pt")["agent"])
    assert all(v.device.type == "cpu" for v in _all_tensors(cpu).values())
    cpu.update(cpu_batch)  # the fused Adam steps with its state now on the CPU
    save_checkpoint(tmp_path / "cpu.pt", {"agent": cpu.state_dict()})
    back, _ = _on("cuda")
    back.load_state_dict(load_checkpoint(tmp_path / "cpu.pt", map_location="cuda")["agent"])
    assert back.num_updates == 2
    assert all(v.device.type == "cuda" for v in _all_tensors(back).values())
    back.update(batch)


@pytest.mark.parametrize(("actor_scale", "activation"), [("biased_softplus", "relu"),
                                                         ("bounded_tanh", "relu"),
                                                         ("biased_softplus", "tanh")])
@pytest.mark.parametrize("critic_loss", ["l2", "smooth_l1"])
def test_the_plain_tensor_losses_are_sacloss_s_losses_and_gradients(actor_scale, critic_loss,
                                                                     activation):
    from sdp_torchrl.agents._plain_sac import sac_losses

    env = make_env("dmc:cartpole-swingup", seed=0)
    cfg = sac_preset("dmc:cartpole-swingup", "preference", "cpu").override(
        hidden_sizes=(32, 32), actor_scale=actor_scale, critic_loss=critic_loss,
        activation=activation)
    agent = SACAgent(cfg, 5, env.action_spec)
    hidden = {type(m) for m in agent.qvalue.modules()} | {type(m) for m in agent.actor.modules()}
    assert (torch.nn.Tanh in hidden) == (activation == "tanh")
    assert (torch.nn.ReLU in hidden) == (activation == "relu")
    with torch.no_grad():
        batch = env.rollout(64, agent.actor, break_when_any_done=False).reshape(-1)
    batch["next", "reward"] = 3 * torch.randn_like(batch["next", "reward"])
    batch["next", "terminated"][::7] = True  # some targets without bootstrap
    torch.manual_seed(1)
    ref = agent.loss(batch.clone())
    torch.manual_seed(1)  # the same draws, in the same order (next actions, then actions)
    new = sac_losses(agent._actor_net, agent.loss.qvalue_network_params,
                     agent.loss.target_qvalue_network_params, agent.loss.log_alpha, batch,
                     reward_key="reward", gamma=cfg.gamma, target_entropy=agent.loss.target_entropy,
                     low=agent._low, high=agent._high, loss_function=critic_loss,
                     activation=activation)
    params = [*agent.loss.actor_network_params.values(True, True),
              *agent.loss.qvalue_network_params.values(True, True), agent.loss.log_alpha]
    for key in ("loss_qvalue", "loss_actor", "loss_alpha", "entropy", "alpha"):
        torch.testing.assert_close(new[key], ref[key], rtol=1e-5, atol=1e-6)
    total = lambda out: out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]  # noqa: E731
    for g_new, g_ref in zip(torch.autograd.grad(total(new), params),
                            torch.autograd.grad(total(ref), params), strict=True):
        torch.testing.assert_close(g_new, g_ref, rtol=1e-4, atol=1e-6)
