"""evaluate() reports the paper's metric: Meta-World success rate in %, success at any step."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from sdp_torchrl.envs import get_task, make_env
from sdp_torchrl.training import evaluate


class _ScriptedSuccessEnv(EnvBase):
    """Episodes of 5 steps; episode k reports success only at step 2 when k % 4 == 0."""

    def __init__(self):
        super().__init__()
        self.task = get_task("metaworld:door-open")
        self.observation_spec = Composite(observation=Unbounded((1,)))
        self.action_spec = Bounded(-1.0, 1.0, (1,))
        self.reward_spec = Unbounded((1,))
        self.full_observation_spec["success"] = Binary(n=1, shape=(1,), dtype=torch.bool)
        self.episode, self.t = -1, 0

    def _reset(self, tensordict=None):
        self.episode, self.t = self.episode + 1, 0
        return TensorDict({"observation": torch.zeros(1), "success": torch.zeros(1, dtype=torch.bool),
                           "done": torch.zeros(1, dtype=torch.bool),
                           "terminated": torch.zeros(1, dtype=torch.bool)})

    def _step(self, tensordict):
        self.t += 1
        success = self.t == 2 and self.episode % 4 == 0
        done = self.t >= 5
        return TensorDict({"observation": torch.zeros(1), "reward": torch.ones(1),
                           "success": torch.tensor([success]),
                           "done": torch.tensor([done]), "terminated": torch.tensor([done])})

    def _set_seed(self, seed):
        return seed


def _zero_policy():
    return TensorDictModule(lambda obs: torch.zeros_like(obs), in_keys=["observation"],
                            out_keys=["action"])


def test_success_rate_is_in_percent_and_counts_success_at_any_step():
    # 10 episodes: 0, 4 and 8 succeed at step 2 and lose the flag afterwards.
    metrics, _ = evaluate(_ScriptedSuccessEnv(), _zero_policy(), 10)
    assert metrics["eval/success_rate"] == 30.0
    assert metrics["eval/score"] == metrics["eval/success_rate"]
    assert metrics["eval/return"] == 5.0


def test_metaworld_env_reports_a_success_rate():
    env = make_env("metaworld:drawer-open", seed=0)
    act_dim = env.action_spec.shape[-1]
    policy = TensorDictModule(lambda obs: torch.zeros(*obs.shape[:-1], act_dim),
                              in_keys=["observation"], out_keys=["action"])
    metrics, _ = evaluate(env, policy, 1)
    env.close()
    assert metrics["eval/score"] == metrics["eval/success_rate"]
    assert metrics["eval/success_rate"] in (0.0, 100.0)
