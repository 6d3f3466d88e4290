"""Sub-optimal data: collection, on-disk format, compatibility checks, pseudo-labels."""

from __future__ import annotations

import json
import os

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.agents import SACConfig, make_actor
from sdp_torchrl.data import (
    LEARNED_REWARD_KEY,
    REQUIRED_KEYS,
    TRAJ_KEY,
    DatasetCorruptError,
    DatasetMismatchError,
    SuboptimalDataset,
    check_compatible,
    collect_suboptimal,
    export_policy,
    fake_transitions,
    load_policy,
    pseudo_label,
    save_policy,
)
from sdp_torchrl.envs import make_env

CARTPOLE = "dmc:cartpole-swingup"


@pytest.fixture(scope="module")
def cartpole_env():
    env = make_env(CARTPOLE, seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def random_data() -> SuboptimalDataset:
    return collect_suboptimal(CARTPOLE, 300, seed=0, progress=False)


@pytest.fixture
def saved(random_data, tmp_path):
    path = tmp_path / "cartpole_random"
    SuboptimalDataset(random_data.data.clone(), dict(random_data.metadata)).save(path)
    return path


def _with(dataset: SuboptimalDataset, data=None, **meta) -> SuboptimalDataset:
    return SuboptimalDataset(dataset.data if data is None else data, {**dataset.metadata, **meta})


# --------------------------------------------------------------------------- collection


def test_random_collection_layout_and_metadata(random_data):
    data, meta = random_data.data, random_data.metadata
    assert data.batch_size == torch.Size([300])
    keys = set(data.keys(include_nested=True, leaves_only=True))
    assert set(REQUIRED_KEYS) | {TRAJ_KEY} <= keys
    # RewardSum's running true return is dropped: the true reward lives only in next.reward.
    assert "episode_reward" not in keys and ("next", "episode_reward") not in keys
    assert data["observation"].shape == (300, 5) and data["action"].shape == (300, 1)
    assert data["observation"].dtype == torch.float32
    # Consecutive transitions chain: s'_t == s_{t+1} within an episode.
    torch.testing.assert_close(data["next", "observation"][:-1], data["observation"][1:])
    # Uniform random actions over [-1, 1]: spread out, inside the bounds.
    action = data["action"]
    assert action.abs().max() <= 1.0 and action.std() > 0.4
    reward = data["next", "reward"]
    assert ((reward >= 0) & (reward <= 1)).all() and reward.std() > 0
    assert (data[TRAJ_KEY] == 0).all()  # 300 < 1000 steps: one episode
    assert meta["env_id"] == CARTPOLE and meta["robot"] == "cartpole"
    assert meta["source"] == "random" and meta["policy_checkpoint"] is None
    assert meta["count"] == 300 and meta["seed"] == 0 and meta["r_min"] is None
    assert meta["fields"]["observation"] == {"shape": [5], "dtype": "float32"}
    assert meta["library_version"] and meta["created"]


def test_collection_spans_several_collector_batches(monkeypatch):
    import sdp_torchrl.data._suboptimal as impl

    monkeypatch.setattr(impl, "_FRAMES_PER_BATCH", 32)
    data = collect_suboptimal(CARTPOLE, 100, progress=False).data
    assert data.batch_size == torch.Size([100])
    # Batches are distinct copies that chain across their boundaries (32, 64, 96).
    torch.testing.assert_close(data["next", "observation"][:-1], data["observation"][1:])
    assert data["step_count"].flatten().tolist() == list(range(100))


def test_collection_is_seeded_and_leaves_global_rng_alone():
    torch.manual_seed(123)
    expected_next_draw = torch.rand(1)
    torch.manual_seed(123)
    a = collect_suboptimal(CARTPOLE, 40, seed=3, progress=False)
    assert torch.rand(1) == expected_next_draw
    b = collect_suboptimal(CARTPOLE, 40, seed=3, progress=False)
    c = collect_suboptimal(CARTPOLE, 40, seed=4, progress=False)
    torch.testing.assert_close(a.data["action"], b.data["action"])
    torch.testing.assert_close(a.data["observation"], b.data["observation"])
    assert not torch.equal(a.data["action"], c.data["action"])


def test_collect_with_env_object_and_path_saves(cartpole_env, tmp_path):
    ds = collect_suboptimal(cartpole_env, 50, seed=1, path=tmp_path / "d", progress=False)
    assert ds.path == tmp_path / "d" and not cartpole_env.is_closed
    assert SuboptimalDataset.load(tmp_path / "d", env=cartpole_env).metadata["count"] == 50


# --------------------------------------------------------------------------- save / load


def test_round_trip_is_equal(random_data, saved, cartpole_env):
    loaded = SuboptimalDataset.load(saved, env=cartpole_env)
    assert loaded.path == saved and len(loaded) == 300
    assert set(loaded.data.keys(True, True)) == set(random_data.data.keys(True, True))
    for key in random_data.data.keys(True, True):
        assert torch.equal(loaded.data[key], random_data.data[key]), key
    assert loaded.metadata == json.loads(json.dumps(random_data.metadata))
    assert json.loads((saved / "metadata.json").read_text())["env_id"] == CARTPOLE


def test_save_refuses_to_overwrite(random_data, saved):
    with pytest.raises(FileExistsError, match="overwrite=True"):
        _with(random_data).save(saved)
    _with(random_data).save(saved, overwrite=True)
    assert len(SuboptimalDataset.load(saved)) == 300


# --------------------------------------------------------------------------- mismatches


def test_missing_key_is_a_mismatch(random_data, cartpole_env, tmp_path):
    stripped = _with(random_data, data=random_data.data.exclude(("next", "reward")))
    with pytest.raises(DatasetMismatchError, match=r"lacks next\.reward"):
        check_compatible(stripped, cartpole_env)
    stripped.save(tmp_path / "stripped")
    with pytest.raises(DatasetMismatchError, match=r"lacks next\.reward"):
        SuboptimalDataset.load(tmp_path / "stripped", env=cartpole_env)


def test_other_robot_is_a_mismatch_naming_shapes_and_robots(random_data):
    pendulum = make_env("dmc:pendulum-swingup", seed=0)
    with pytest.raises(DatasetMismatchError) as err:
        check_compatible(random_data, pendulum)
    pendulum.close()
    msg = str(err.value)
    assert "dataset observation shape (5,) != env observation shape (3,)" in msg
    assert "dmc:cartpole-swingup (robot cartpole)" in msg
    assert "dmc:pendulum-swingup (robot pendulum)" in msg
    assert "transfer needs the same robot" in msg
    assert issubclass(DatasetMismatchError, ValueError)


def test_other_robot_with_equal_shapes_is_still_a_mismatch(random_data, cartpole_env):
    with pytest.raises(DatasetMismatchError, match="robot acrobot.*robot cartpole"):
        check_compatible(_with(random_data, robot="acrobot", env_id="dmc:acrobot-x"), cartpole_env)


def test_shape_and_dtype_mismatch(random_data, cartpole_env):
    data = random_data.data.clone()
    data["observation"] = data["observation"].double()
    with pytest.raises(DatasetMismatchError, match="observation dtype float64 != env observation dtype float32"):
        check_compatible(_with(random_data, data=data), cartpole_env)
    data = random_data.data.clone()
    data["action"] = torch.zeros(300, 2)
    with pytest.raises(DatasetMismatchError, match=r"action shape \(2,\) != env action shape \(1,\)"):
        check_compatible(_with(random_data, data=data), cartpole_env)


def test_same_robot_transfer_is_accepted(tmp_path):
    stand = collect_suboptimal("dmc:walker-stand", 100, seed=0, path=tmp_path / "w", progress=False)
    walk = make_env("dmc:walker-walk", seed=0)
    check_compatible(stand, walk)
    loaded = SuboptimalDataset.load(tmp_path / "w", env=walk)
    walk.close()
    # The dataset keeps its SOURCE env id.
    assert loaded.env_id == "dmc:walker-stand" and loaded.metadata["robot"] == "walker"
    assert loaded.data["observation"].shape == (100, 24)


# --------------------------------------------------------------------------- damaged files


def test_truncated_memmap_file_is_corrupt(saved):
    file = saved / "data" / "next" / "observation.memmap"
    os.truncate(file, file.stat().st_size // 2)
    with pytest.raises(DatasetCorruptError, match=str(file)) as err:
        SuboptimalDataset.load(saved)
    assert "truncated" in str(err.value)


def test_missing_memmap_file_is_corrupt(saved):
    (saved / "data" / "action.memmap").unlink()
    with pytest.raises(DatasetCorruptError, match="action.memmap is missing"):
        SuboptimalDataset.load(saved)


def test_corrupt_or_missing_metadata(saved):
    meta = saved / "metadata.json"
    meta.write_text(meta.read_text()[:40])
    with pytest.raises(DatasetCorruptError, match="not valid JSON"):
        SuboptimalDataset.load(saved)
    meta.write_text(json.dumps({"format": "sdp_torchrl.suboptimal_dataset"}))
    with pytest.raises(DatasetCorruptError, match="lacks"):
        SuboptimalDataset.load(saved)
    meta.unlink()
    with pytest.raises(DatasetCorruptError, match="metadata.json is missing"):
        SuboptimalDataset.load(saved)
    with pytest.raises(FileNotFoundError):
        SuboptimalDataset.load(saved / "nowhere")


def test_count_disagreeing_with_metadata_is_corrupt(saved):
    meta_path = saved / "metadata.json"
    meta = json.loads(meta_path.read_text())
    meta["count"] = 301
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(DatasetCorruptError, match="301 transitions"):
        SuboptimalDataset.load(saved)


def test_nan_in_observation_or_action_is_rejected(random_data, saved):
    # Written into the file behind the library's back, as disk damage would.
    on_disk = TensorDict.load_memmap(saved / "data")
    on_disk["action"][7, 0] = float("inf")
    with pytest.raises(DatasetCorruptError, match="action holds NaN/inf in 1 transition.*index 7"):
        SuboptimalDataset.load(saved)
    data = random_data.data.clone()
    data["observation"][3, 0] = float("nan")
    with pytest.raises(DatasetCorruptError, match="observation holds NaN/inf"):
        _with(random_data, data=data).save(saved.parent / "nan")


# --------------------------------------------------------------------------- pseudo-labels


def test_pseudo_label_sets_r_min_everywhere_and_keeps_true_reward(random_data):
    true_reward = random_data.data["next", "reward"].clone()
    labelled = pseudo_label(random_data, -1.5)
    label = labelled.data[LEARNED_REWARD_KEY]
    assert label.shape == true_reward.shape and label.dtype == torch.float32
    assert (label == -1.5).all()
    assert torch.equal(labelled.data["next", "reward"], true_reward)
    assert labelled.r_min == -1.5 and labelled.metadata["pseudo_label_key"] == "next.learned_reward"
    # The input is untouched: no label, no r_min.
    assert LEARNED_REWARD_KEY not in random_data.data.keys(True)
    assert random_data.r_min is None
    # Default r_min is the source task's (0 for DMControl), and TensorDicts work too.
    assert (pseudo_label(random_data).data[LEARNED_REWARD_KEY] == 0).all()
    td = pseudo_label(random_data.data, 2.0)
    assert isinstance(td, TensorDict) and (td[LEARNED_REWARD_KEY] == 2.0).all()
    with pytest.raises(ValueError, match="r_min is required"):
        pseudo_label(random_data.data)


def test_pseudo_label_of_loaded_dataset_does_not_touch_disk(saved, tmp_path):
    labelled = pseudo_label(SuboptimalDataset.load(saved), 0.0)
    assert LEARNED_REWARD_KEY not in SuboptimalDataset.load(saved).data.keys(True)
    labelled.save(tmp_path / "labelled")
    again = SuboptimalDataset.load(tmp_path / "labelled")
    assert again.r_min == 0.0 and (again.data[LEARNED_REWARD_KEY] == 0).all()


# --------------------------------------------------------------------------- ablation sources


def test_fake_transitions_are_standard_normal(cartpole_env, tmp_path):
    fake = fake_transitions(cartpole_env, 4000, seed=0)
    obs, act = fake.data["observation"], fake.data["action"]
    assert obs.shape == (4000, 5) and act.shape == (4000, 1) and obs.dtype == torch.float32
    for x in (obs, act, fake.data["next", "observation"]):
        assert abs(x.mean().item()) < 0.05 and abs(x.std().item() - 1) < 0.05
    assert act.abs().max() > 1.0  # not clipped to the action bounds, as in the paper
    assert fake.source == "fake-normal" and fake.env_id == CARTPOLE
    assert fake.data["next", "reward"].isnan().all()  # no env produced a reward
    check_compatible(fake, cartpole_env)
    assert torch.equal(fake_transitions(cartpole_env, 4000, seed=0).data["observation"], obs)
    assert not torch.equal(fake_transitions(cartpole_env, 4000, seed=1).data["observation"], obs)
    fake.save(tmp_path / "fake")
    assert SuboptimalDataset.load(tmp_path / "fake", env=cartpole_env).source == "fake-normal"


def test_checkpoint_policy_source(cartpole_env, tmp_path):
    cfg = SACConfig(hidden_sizes=(16, 16))
    actor = make_actor(cfg, 5, cartpole_env.action_spec)
    ckpt = save_policy(tmp_path / "policy.pt", actor, CARTPOLE, cfg)

    rebuilt = load_policy(ckpt, cartpole_env)
    for (name, p), q in zip(actor.state_dict().items(), rebuilt.state_dict().values(), strict=True):
        assert torch.equal(p, q), name

    ds = collect_suboptimal(cartpole_env, 100, policy=ckpt, seed=0, progress=False)
    assert ds.source == str(ckpt) and ds.metadata["policy_checkpoint"] == str(ckpt)
    keys = set(ds.data.keys(True, True))
    assert "loc" not in keys and "scale" not in keys  # the policy's outputs are dropped
    assert len(ds) == 100 and ds.data["action"].abs().max() <= 1.0

    hq = collect_suboptimal(cartpole_env, 20, policy=ckpt, source="high-quality", progress=False)
    assert hq.source == f"high-quality: {ckpt}"

    pendulum = make_env("dmc:pendulum-swingup", seed=0)
    with pytest.raises(ValueError, match="robot cartpole.*robot pendulum"):
        load_policy(ckpt, pendulum)
    pendulum.close()


def test_export_policy_saves_a_sac_runs_actor(cartpole_env, tmp_path):
    from sdp_torchrl.agents import SACAgent
    from sdp_torchrl.training import save_checkpoint

    cfg = SACConfig(hidden_sizes=(16, 16))
    agent = SACAgent(cfg, 5, cartpole_env.action_spec, reward_key="reward")
    with torch.no_grad():  # weights a fresh actor would not have
        for p in agent.actor.parameters():
            p.add_(0.5)
    save_checkpoint(tmp_path / "sac" / "checkpoint" / "state.pt", {"agent": agent.state_dict()})
    path = export_policy(tmp_path / "policy.pt", tmp_path / "sac", CARTPOLE, cfg)
    assert path == tmp_path / "policy.pt"
    rebuilt = load_policy(path, cartpole_env)
    for (name, p), q in zip(agent.actor.state_dict().items(), rebuilt.state_dict().values(),
                            strict=True):
        assert torch.equal(p, q), name


@pytest.mark.parametrize("source, target", [
    ("dmc:quadruped-walk", "dmc:quadruped-run"),
    ("metaworld:drawer-open", "metaworld:door-open"),
])
def test_the_papers_other_transfer_pairs_are_accepted(source, target):
    # sec:Transfer_exp: the prior and target tasks share the robot, so their spaces agree.
    data = collect_suboptimal(source, 20, seed=0, progress=False)
    env = make_env(target)
    check_compatible(data, env)
    env.close()


def test_a_manipulation_dataset_is_rejected_for_a_locomotion_robot():
    data = collect_suboptimal("metaworld:drawer-open", 20, seed=0, progress=False)
    env = make_env("dmc:walker-walk")
    with pytest.raises(DatasetMismatchError) as err:
        check_compatible(data, env)
    env.close()
    msg = str(err.value)
    assert "observation shape (39,) != env observation shape (24,)" in msg
    assert "robot sawyer" in msg and "robot walker" in msg and "transfer needs the same robot" in msg
