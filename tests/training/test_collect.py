"""make_collector: the env on the CPU, the policy and the batches on the training device."""

from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs.utils import RandomPolicy

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig
from sdp_torchrl.training import evaluate, make_collector


@pytest.fixture(scope="module")
def env():
    return make_env("dmc:pendulum-swingup", seed=0)


def test_the_actor_runs_on_its_device_and_batches_arrive_there(env, device):
    agent = SACAgent(SACConfig(hidden_sizes=(8,)), 3, env.action_spec, device=device)
    collector = make_collector(env, agent.actor, frames_per_batch=4, total_frames=8,
                               device=device)
    assert (collector.env_device, collector.policy_device, collector.storing_device) == (
        torch.device("cpu"), device, device)
    # The agent's own actor, not a copy the agent's updates would never reach.
    assert collector.get_weights_fn is None
    batches = list(collector)
    collector.shutdown(close_env=False)
    assert [b.device for b in batches] == [device, device]
    assert {v.device for v in batches[0].values(True, True)} == {device}
    assert env.device == torch.device("cpu")  # the simulator never leaves the CPU


def test_a_parameter_free_policy_draws_on_the_env_device(env, device):
    collector = make_collector(env, RandomPolicy(env.action_spec), frames_per_batch=4,
                               total_frames=4, device=device)
    assert collector.policy_device == torch.device("cpu")
    assert next(iter(collector)).device == device
    collector.shutdown(close_env=False)


def test_a_policy_elsewhere_is_refused_rather_than_silently_copied(env):
    # meta: a second device type every machine has (it cannot run, which is not needed).
    policy = TensorDictModule(nn.Linear(3, 1, device="meta"), in_keys=["observation"],
                              out_keys=["action"])
    with pytest.raises(ValueError, match=r"\['meta'\].*cpu.*device="):
        make_collector(env, policy, frames_per_batch=4, total_frames=4, device="cpu")


def test_a_stray_buffer_elsewhere_is_refused_too(env):
    # TorchRL compares buffers as well as parameters, and copies the policy on a mismatch.
    net = nn.Linear(3, 1)
    net.register_buffer("scale", torch.ones(1, device="meta"))
    policy = TensorDictModule(net, in_keys=["observation"], out_keys=["action"])
    with pytest.raises(ValueError, match=r"parameters or buffers are on \['meta'\]"):
        make_collector(env, policy, frames_per_batch=4, total_frames=4, device="cpu")


def test_evaluation_runs_a_policy_on_any_device_in_the_cpu_env(env, device):
    agent = SACAgent(SACConfig(hidden_sizes=(8,)), 3, env.action_spec, device=device)
    metrics, _ = evaluate(make_env("dmc:pendulum-swingup", seed=1), agent.actor, 1)
    assert set(metrics) == {"eval/return", "eval/score"}
