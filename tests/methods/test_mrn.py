"""MRN: the inner TD step, the outer preference loss through it, and the trainer."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.envs import make_env
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods._mrn import (
    MRNConfig,
    MRNTrainer,
    critic_td_loss,
    inner_critic_step,
    meta_update,
    mrn_outer_loss,
    mrn_preset,
)
from sdp_torchrl.rewards import RewardEnsemble, predict_reward
from sdp_torchrl.training import RunLogger, read_metrics

OBS, ACT, B, N, T = 5, 1, 12, 6, 4
ENV_ID = "dmc:cartpole-swingup"


@pytest.fixture(scope="module")
def action_spec():
    return make_env(ENV_ID).action_spec


def _agent(action_spec, seed: int = 0) -> SACAgent:
    torch.manual_seed(seed)
    cfg = sac_preset(ENV_ID, "preference", "cpu").override(hidden_sizes=(16, 16), batch_size=B)
    return SACAgent(cfg, OBS, action_spec, reward_key="learned_reward")


def _batch(dtype=torch.float32) -> TensorDict:
    g = torch.Generator().manual_seed(1)
    done = torch.zeros(B, 1, dtype=torch.bool)
    return TensorDict(
        observation=torch.randn(B, OBS, generator=g, dtype=dtype),
        action=torch.rand(B, ACT, generator=g, dtype=dtype) * 2 - 1,
        next=TensorDict(observation=torch.randn(B, OBS, generator=g, dtype=dtype),
                        done=done, terminated=done.clone(),
                        learned_reward=torch.zeros(B, 1, dtype=dtype), batch_size=[B]),
        batch_size=[B])


def _pairs(dtype=torch.float32) -> TensorDict:
    g = torch.Generator().manual_seed(2)

    def seg():
        return TensorDict(observation=torch.randn(N, T, OBS, generator=g, dtype=dtype),
                          action=torch.rand(N, T, ACT, generator=g, dtype=dtype) * 2 - 1,
                          batch_size=[N, T])

    return TensorDict(segment_0=seg(), segment_1=seg(),
                      label=torch.tensor([1.0, 0.0, 0.5, 1.0, 0.0, 1.0]),
                      mask=torch.tensor([True, True, True, True, True, False]), batch_size=[N])


def _reward_model(seed: int = 3) -> RewardEnsemble:
    torch.manual_seed(seed)
    return RewardEnsemble(OBS, ACT, num_members=3, hidden_sizes=(16,))


def _reward_grads(agent, model, inner_lr):
    torch.manual_seed(4)
    out = mrn_outer_loss(agent.loss, model, _batch(), _pairs(), inner_lr=inner_lr)
    return torch.autograd.grad(out["loss_reward"], list(model.parameters()), allow_unused=True)


# ------------------------------------------------------------------ config
def test_preset_follows_the_baseline_table():
    assert mrn_preset("dmc:walker-walk").meta_steps == 1_000
    assert mrn_preset("dmc:quadruped-walk").meta_steps == 3_000
    assert mrn_preset("metaworld:door-open").meta_steps == 10_000
    assert mrn_preset("dmc:cheetah-run", "cpu").meta_steps == 5_000
    assert MRNConfig().meta_steps == 5_000 and MRNConfig().inner_lr is None
    with pytest.raises(ValueError, match="scale"):
        mrn_preset("dmc:walker-walk", "gpu")
    with pytest.raises(ValueError, match="q_reduction"):
        MRNConfig(q_reduction="max")
    with pytest.raises(ValueError, match="Unknown"):
        MRNConfig().override(meta_step=3)


# -------------------------------------------------------------- inner step
def test_td_loss_equals_sacloss_critic_loss(action_spec):
    """With r̂ written where SACLoss reads it and one seed for a' ~ π, the two agree."""
    agent = _agent(action_spec)
    # Move the targets away from the critics, so that a mix-up between them shows.
    with torch.no_grad():
        agent.loss.target_qvalue_network_params.apply_(lambda t: t.mul_(0.5))
        agent.loss.log_alpha.fill_(-0.7)
    model, batch = _reward_model(), _batch()
    reward = model.member_rewards(batch["observation"], batch["action"]).mean(-1)
    batch.set(("next", "learned_reward"), reward.detach().unsqueeze(-1))
    torch.manual_seed(5)
    expected, _ = agent.loss.qvalue_v2_loss(batch)
    torch.manual_seed(5)
    ours = critic_td_loss(agent.loss, agent.loss.qvalue_network_params, batch, reward)
    torch.testing.assert_close(ours, expected)


def test_inner_step_is_one_sgd_step_and_leaves_the_critics_alone(action_spec):
    agent = _agent(action_spec)
    model, batch = _reward_model(), _batch()
    before = agent.loss.qvalue_network_params.detach().clone()
    torch.manual_seed(6)
    theta_prime = inner_critic_step(agent.loss, model, batch, lr=0.1)
    # The same TD loss, differentiated directly w.r.t. a copy of θ.
    theta = before.clone()
    leaves = {k: theta.get(k).requires_grad_() for k in theta.keys(True, True)}
    reward = model.member_rewards(batch["observation"], batch["action"]).mean(-1)
    torch.manual_seed(6)
    grads = torch.autograd.grad(critic_td_loss(agent.loss, theta, batch, reward),
                                list(leaves.values()))
    for (key, leaf), grad in zip(leaves.items(), grads, strict=True):
        torch.testing.assert_close(theta_prime.get(key), leaf - 0.1 * grad)
        assert theta_prime.get(key).requires_grad  # the graph to φ is kept
    assert (agent.loss.qvalue_network_params == before).all()


# -------------------------------------------------------------- outer step
def test_outer_gradient_goes_through_the_inner_step(action_spec):
    agent, model = _agent(action_spec), _reward_model()
    zero = _reward_grads(agent, model, inner_lr=0.0)
    assert all(g is None or (g == 0).all() for g in zero)
    grads = _reward_grads(agent, model, inner_lr=1e-2)
    assert any(g is not None and g.abs().sum() > 0 for g in grads)


def test_meta_update_moves_only_the_reward_model(action_spec):
    agent, model = _agent(action_spec), _reward_model()
    agent_before = {k: v.detach().clone() for k, v in agent.loss.state_dict().items()}
    reward_before = [p.detach().clone() for p in model.parameters()]
    optim = torch.optim.Adam(model.parameters(), lr=1e-3)
    metrics = meta_update(agent.loss, model, optim, _batch(), _pairs(), inner_lr=1e-2)
    assert set(metrics) == {"outer_loss", "accuracy"} and metrics["outer_loss"] > 0
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.parameters())
    assert any(not torch.equal(p, q) for p, q in zip(model.parameters(), reward_before, strict=True))
    for key, value in agent.loss.state_dict().items():
        assert torch.equal(value, agent_before[key]), key
    for p in agent.loss.parameters():
        assert p.grad is None


def test_outer_gradient_matches_finite_differences(action_spec):
    """d(outer loss)/dφ_j against central differences, in float64."""
    agent, model = _agent(action_spec), _reward_model()
    agent.loss.double()
    model.double()
    batch, pairs = _batch(torch.float64), _pairs(torch.float64)
    lr = 0.5  # large, so the second-order path dominates rounding

    def outer() -> torch.Tensor:
        torch.manual_seed(7)  # the same a' ~ π(·|s') on every evaluation
        return mrn_outer_loss(agent.loss, model, batch, pairs, inner_lr=lr)["loss_reward"]

    weight = next(model.parameters())
    (grad,) = torch.autograd.grad(outer(), [weight])
    flat_index = int(grad.abs().flatten().argmax())
    idx = tuple(int(i) for i in torch.unravel_index(torch.tensor(flat_index), grad.shape))
    eps = 1e-6
    with torch.no_grad():
        weight[idx] += eps
        up = outer().item()
        weight[idx] -= 2 * eps
        down = outer().item()
        weight[idx] += eps
    assert grad[idx].abs() > 1e-6
    torch.testing.assert_close(grad[idx].item(), (up - down) / (2 * eps), rtol=1e-5, atol=1e-9)


def test_min_reduction_differs_from_mean(action_spec):
    agent, model = _agent(action_spec), _reward_model()
    torch.manual_seed(8)
    mean = mrn_outer_loss(agent.loss, model, _batch(), _pairs(), inner_lr=1e-2)
    torch.manual_seed(8)
    low = mrn_outer_loss(agent.loss, model, _batch(), _pairs(), inner_lr=1e-2, q_reduction="min")
    assert not torch.isclose(mean["loss_reward"], low["loss_reward"])
    assert int(mean["num_queries"]) == N - 1  # the masked pair is dropped


# ----------------------------------------------------------------- trainer
def test_meta_steps_run_when_the_counter_crosses_a_multiple():
    calls = []
    fake = SimpleNamespace(method_cfg=MRNConfig(meta_steps=200), step=0,
                           meta_step=lambda: calls.append(fake.step))
    for size in (150, 150, 100, 1, 399, 1):  # steps 150, 300, 400, 401, 800, 801
        fake.step += size
        MRNTrainer.after_env_steps(fake, TensorDict(batch_size=[size]))
    assert calls == [300, 400, 800]


def test_smoke_run_does_meta_updates_and_relabels(tmp_path):
    sac_cfg = sac_preset(ENV_ID, "preference", "cpu").override(hidden_sizes=(16, 16),
                                                               batch_size=16)
    fb_cfg = feedback_preset(ENV_ID, "preference", scale="cpu").override(
        reward_model={"max_epochs": 3, "hidden_sizes": (16, 16)},
        queries={"per_session": 4, "budget": 10},
        schedule={"random_steps": 600, "unsup_steps": 200, "learning_steps": 800,
                  "feedback_frequency": 200, "reset_updates": 5})
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = MRNTrainer.build(ENV_ID, sac_cfg, fb_cfg, tmp_path, logger, eval_every=800,
                               eval_episodes=1, progress=False,
                               method_cfg=MRNConfig(meta_steps=200))
    summary = trainer.train()
    assert summary["steps"] == 1600 and summary["labels"] == 10
    # The first labels arrive at step 800, after that step's meta check: 1000 ... 1600.
    assert trainer.meta_updates == 4
    metrics = read_metrics(tmp_path)
    steps, counts = metrics["mrn/meta_updates"]
    assert list(steps) == [1000, 1200, 1400, 1600] and list(counts) == [1, 2, 3, 4]
    assert "mrn/outer_loss" in metrics and "mrn/accuracy" in metrics
    # The budget is spent at step 1200, so the last reward change is the meta step at
    # 1600: every stored learned reward must come from the model as it is now.
    stored = trainer.buffer.storage._storage[: len(trainer.buffer)]
    with torch.no_grad():
        mean, _ = predict_reward(trainer.reward_model, stored["observation"], stored["action"])
    torch.testing.assert_close(stored["next", "learned_reward"], mean, rtol=1e-4, atol=1e-5)
    assert trainer.extra_state() == {"meta_updates": 4}
    trainer.load_extra_state({"meta_updates": 7})
    assert trainer.meta_updates == 7
