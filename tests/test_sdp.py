import logging

import pytest
import torch
from torchrl.data import LazyTensorStorage, ReplayBuffer

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig
from sdp_torchrl.data import PRIOR_KEY, collect_suboptimal, make_agent_buffer, pseudo_label
from sdp_torchrl.rewards import LearnedReward, RewardEnsemble
from sdp_torchrl.sdp import (
    agent_update_phase,
    pretrain_reward_model,
    start_agent_update,
    start_feedback_phase,
)


@pytest.fixture(scope="module")
def dataset():
    env = make_env("dmc:cartpole-swingup", seed=0)
    return pseudo_label(collect_suboptimal(env, 1200, seed=0, progress=False), 0.0)


@pytest.mark.parametrize("form", ["per_transition", "segment_sum"])
def test_pretraining_brings_predictions_to_r_min(dataset, form):
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1, output_activation="leaky_relu")
    # Start far from r_min so the test cannot pass by initialisation alone.
    with torch.no_grad():
        model.layers[-1].bias.fill_(0.5)
    metrics = pretrain_reward_model(model, dataset, 0.0, form=form, max_epochs=30,
                                    progress=False)
    assert model.output_activation == "tanh"
    with torch.no_grad():
        pred = model.member_rewards(dataset.data["observation"], dataset.data["action"])
    assert abs(float(pred.mean())) < 0.05
    assert metrics["reward_model/pretrain_converged"] == 1.0
    assert abs(metrics["reward_model/pretrain_pred_mean"] - float(pred.mean())) < 1e-4
    # Not the zero-weight solution (the appendix's zero-weight study differs from SDP).
    assert all(p.abs().sum() > 0 for p in model.parameters())


def test_pretraining_stops_at_its_target_mse_and_steps_a_given_optimizer(dataset):
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1)
    loose = pretrain_reward_model(model, dataset, 0.0, max_epochs=30, target_mse=10.0,
                                  progress=False)
    assert loose["reward_model/pretrain_epochs"] == 1  # any MSE of a tanh output is < 10
    optim = torch.optim.Adam(model.parameters(), lr=3e-4)
    strict = pretrain_reward_model(model, dataset, 0.0, max_epochs=3, target_mse=1e-12,
                                   optimizer=optim, progress=False)
    assert strict["reward_model/pretrain_epochs"] == 3
    assert strict["reward_model/pretrain_converged"] == 0.0
    steps_per_epoch = -(-dataset.data.batch_size[0] // 128)
    first = next(iter(model.parameters()))
    assert int(optim.state[first]["step"]) == 3 * steps_per_epoch  # the given one stepped


def test_pretraining_with_a_nonzero_r_min(dataset):
    model = RewardEnsemble(5, 1)
    pretrain_reward_model(model, dataset, -0.5, max_epochs=60, progress=False)
    with torch.no_grad():
        pred = model.member_rewards(dataset.data["observation"], dataset.data["action"])
    assert abs(float(pred.mean()) + 0.5) < 0.05


def test_r_min_outside_the_activation_range_fails(dataset):
    model = RewardEnsemble(5, 1)
    with pytest.raises(ValueError, match="tanh"):
        pretrain_reward_model(model, dataset, -1.0, progress=False)


def test_activation_swap_for_the_feedback_phase_is_logged(caplog):
    model = RewardEnsemble(5, 1, output_activation="tanh")
    weights = [p.clone() for p in model.parameters()]
    with caplog.at_level(logging.INFO, logger="sdp_torchrl.rewards"):
        start_feedback_phase(model, "leaky_relu")
    assert model.output_activation == "leaky_relu"
    assert "tanh -> leaky_relu" in caplog.text
    assert all(torch.equal(a, b) for a, b in zip(weights, model.parameters(), strict=False))


def test_agent_update_phase(dataset):
    torch.manual_seed(0)
    env = make_env("dmc:cartpole-swingup", seed=1)
    model = RewardEnsemble(5, 1, hidden_sizes=(32, 32))
    pretrain_reward_model(model, dataset, 0.0, progress=False)
    env.append_transform(LearnedReward(model))
    agent = SACAgent(SACConfig(hidden_sizes=(32, 32), batch_size=32), 5, env.action_spec,
                     reward_key="learned_reward")
    buffer = make_agent_buffer(5000, 32, prefill=dataset)
    pool = ReplayBuffer(storage=LazyTensorStorage(1000))
    updates_before = agent.num_updates
    def store(batch):  # the agent buffer, then the query pool (the trainer's fairness rule)
        batch = batch.reshape(-1).exclude("loc", "scale")
        buffer.extend(batch)
        pool.extend(batch)

    start_agent_update(agent, buffer, model, reset_updates=5)
    assert agent.num_updates == updates_before + 5
    metrics = agent_update_phase(agent, env, buffer, num_steps=60, store=store, progress=False)
    assert metrics["train/agent_update_steps"] == 60
    assert agent.num_updates == updates_before + 5 + 60
    assert len(buffer) == len(dataset) + 60
    rows = buffer.rows()
    # The prior data was relabelled with the pre-trained model (no longer exactly r_min).
    assert not (rows["next", "learned_reward"][: len(dataset)] == 0.0).all()
    # Online rows carry r̂ from the env transform and are not marked prior.
    assert not rows[PRIOR_KEY][len(dataset): len(buffer)].any()
    # The query pool got only the agent's own transitions.
    assert len(pool) == 60
    assert (pool[:]["collector", "traj_ids"] >= 0).all()


def test_agent_update_phase_refuses_an_oracle_agent(dataset):
    env = make_env("dmc:cartpole-swingup", seed=1)
    model = RewardEnsemble(5, 1)
    agent = SACAgent(SACConfig(hidden_sizes=(16,), batch_size=8), 5, env.action_spec)
    buffer = make_agent_buffer(5000, 8, prefill=dataset)
    with pytest.raises(ValueError, match="learned_reward"):
        start_agent_update(agent, buffer, model)
    with pytest.raises(ValueError, match="learned_reward"):
        agent_update_phase(agent, env, buffer, num_steps=4, store=buffer.extend, progress=False)
