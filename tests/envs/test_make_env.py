import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from sdp_torchrl import TASKS, UnknownEnvError, get_task, make_env, render_frame

DMC_IDS = [i for i in TASKS if i.startswith("dmc:")]
MW_IDS = [i for i in TASKS if i.startswith("metaworld:")]

PAPER_IDS = {
    "dmc:walker-walk", "dmc:walker-stand", "dmc:cheetah-run", "dmc:quadruped-walk",
    "dmc:quadruped-run", "dmc:cartpole-swingup", "dmc:pendulum-swingup", "metaworld:hammer",
    "metaworld:door-unlock", "metaworld:door-lock", "metaworld:drawer-open",
    "metaworld:window-open", "metaworld:door-open",
}

OBS_ACT = {
    "dmc:walker-walk": (24, 6), "dmc:walker-stand": (24, 6), "dmc:cheetah-run": (17, 6),
    "dmc:quadruped-walk": (78, 12), "dmc:quadruped-run": (78, 12),
    "dmc:cartpole-swingup": (5, 1), "dmc:pendulum-swingup": (3, 1),
}


def test_every_paper_task_is_registered():
    assert set(TASKS) == PAPER_IDS


@pytest.mark.parametrize("env_id", sorted(PAPER_IDS))
def test_env_builds_and_passes_spec_checks(env_id):
    env = make_env(env_id, seed=0)
    check_env_specs(env, seed=0)
    obs = env.observation_spec["observation"]
    assert obs.dtype == torch.float32
    td = env.rollout(3)
    assert td["observation"].dtype == torch.float32
    assert td["action"].dtype == torch.float32
    expected = OBS_ACT.get(env_id, (39, 4))
    assert (obs.shape[-1], env.action_spec.shape[-1]) == expected
    for key in ["step_count", "is_init", "episode_reward"]:
        assert ("next", key) in td.keys(True)
    if env_id.startswith("metaworld:"):
        assert td["next", "success"].dtype == torch.bool
    else:
        assert "success" not in td["next"].keys()
    env.close()


@pytest.mark.parametrize("env_id", DMC_IDS)
def test_dmc_metric_rmin_and_length(env_id):
    task = get_task(env_id)
    assert task.metric == "return"
    assert task.r_min == 0.0
    assert task.reward_range == (0.0, 1.0)
    assert task.episode_length == 1000


@pytest.mark.parametrize("env_id", MW_IDS)
def test_metaworld_metric_rmin_and_length(env_id):
    task = get_task(env_id)
    assert task.metric == "success_rate"
    assert task.r_min == 0.0
    assert task.reward_range == (0.0, 10.0)
    assert task.episode_length == 500
    assert task.robot == "sawyer"


def test_episode_truncates_at_suite_length():
    env = make_env("dmc:pendulum-swingup", seed=1)
    td = env.rollout(1500, break_when_any_done=True)
    assert td.shape == (1000,)
    assert td["next", "truncated"][-1].item()
    assert td["next", "step_count"][-1].item() == 1000
    # RewardSum keeps the running true return.
    assert torch.isclose(td["next", "episode_reward"][-1], td["next", "reward"].sum(), atol=1e-3)


def test_rewards_lie_in_the_declared_range():
    for env_id in ["dmc:cartpole-swingup", "metaworld:drawer-open"]:
        env = make_env(env_id, seed=0)
        r = env.rollout(200)["next", "reward"]
        low, high = env.task.reward_range
        assert r.min() >= low and r.max() <= high


def test_unknown_id_lists_known_ones():
    with pytest.raises(UnknownEnvError) as err:
        make_env("dmc:walker-run")
    msg = str(err.value)
    assert "dmc:walker-run" in msg
    for env_id in PAPER_IDS:
        assert env_id in msg


def test_missing_prefix_gets_a_hint():
    with pytest.raises(UnknownEnvError, match="suite prefix"):
        get_task("walker-walk")


@pytest.mark.parametrize("env_id", ["dmc:cartpole-swingup", "metaworld:door-open"])
def test_headless_rendering(env_id):
    env = make_env(env_id, seed=0, render_size=48)
    env.reset()
    frame = render_frame(env)
    assert frame.shape == (48, 48, 3) and frame.dtype == np.uint8
    assert frame.std() > 1.0  # not a blank image
