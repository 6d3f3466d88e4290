import torch
from tensordict import TensorDict

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig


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
