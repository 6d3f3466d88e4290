import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, SACConfig
from sdp_torchrl.data import make_agent_buffer
from sdp_torchrl.rewards import LearnedReward, RewardEnsemble, relabel_buffer_


def _model(obs_dim=3, act_dim=1, seed=0):
    torch.manual_seed(seed)
    return RewardEnsemble(obs_dim, act_dim, hidden_sizes=(16, 16), output_activation="leaky_relu")


def _rows(n, obs_dim=3, act_dim=1, start=0):
    g = torch.Generator().manual_seed(start)
    return TensorDict({
        "observation": torch.randn(n, obs_dim, generator=g),
        "action": torch.rand(n, act_dim, generator=g) * 2 - 1,
        ("next", "observation"): torch.randn(n, obs_dim, generator=g),
        ("next", "reward"): torch.rand(n, 1, generator=g),
        ("next", "learned_reward"): torch.full((n, 1), -7.0),
        ("next", "learned_reward_std"): torch.full((n, 1), -7.0),
        ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
        ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
        ("collector", "traj_ids"): torch.full((n,), start, dtype=torch.long),
    }, [n])


def _direct(model, obs, act):
    with torch.no_grad():
        members = torch.stack([model.member_rewards(o[None], a[None])[0] for o, a in zip(obs, act, strict=False)])
    return members.mean(-1, keepdim=True), members.std(-1, keepdim=True, unbiased=False)


def test_env_transform_matches_the_model_called_directly():
    env = make_env("dmc:pendulum-swingup", seed=0)
    model = _model()
    env.append_transform(LearnedReward(model))
    check_env_specs(env)
    td = env.rollout(20)
    mean, std = _direct(model, td["observation"], td["action"])
    # r̂(s_t, a_t) is written under "next", beside the true reward of the same transition.
    assert torch.allclose(td["next", "learned_reward"], mean, atol=1e-6)
    assert torch.allclose(td["next", "learned_reward_std"], std, atol=1e-6)
    assert not torch.allclose(td["next", "learned_reward"], td["next", "reward"])


def test_a_batch_labelled_after_collection_gets_the_per_step_labels():
    model = _model()
    deferred = LearnedReward(model, per_step=False)
    env = make_env("dmc:pendulum-swingup", seed=0)
    env.append_transform(deferred)
    check_env_specs(env)
    td = env.rollout(20)
    # The steps carry zeros until the batch is labelled...
    assert (td["next", "learned_reward"] == 0).all()
    assert (td["next", "learned_reward_std"] == 0).all()
    deferred(td)
    # ...then r̂(s_t, a_t) of each transition, as the per-step transform writes it.
    mean, std = _direct(model, td["observation"], td["action"])
    assert torch.allclose(td["next", "learned_reward"], mean, atol=1e-6)
    assert torch.allclose(td["next", "learned_reward_std"], std, atol=1e-6)


def test_buffer_transform_labels_each_sample_with_the_current_model():
    model = _model()
    buffer = make_agent_buffer(100, 16, transform=LearnedReward(model))
    buffer.extend(_rows(50))
    batch = buffer.sample()
    mean, _ = _direct(model, batch["observation"], batch["action"])
    assert torch.allclose(batch["next", "learned_reward"], mean, atol=1e-6)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.1)
    batch = buffer.sample()
    mean, _ = _direct(model, batch["observation"], batch["action"])
    assert torch.allclose(batch["next", "learned_reward"], mean, atol=1e-6)
    # The storage itself is untouched by a lazy transform.
    assert (buffer.storage._storage["next", "learned_reward"][:50] == -7.0).all()


@pytest.mark.parametrize("chunk_size", [7, 64, 100_000])
def test_relabel_equals_row_by_row_recomputation(chunk_size):
    model = _model()
    buffer = make_agent_buffer(60, 8, prefill=_rows(20, start=1))
    buffer.extend(_rows(30, start=2))
    assert relabel_buffer_(buffer, model, chunk_size=chunk_size) == 50
    store = buffer.storage._storage
    mean, std = _direct(model, store["observation"][:50], store["action"][:50])
    assert torch.allclose(store["next", "learned_reward"][:50], mean, atol=1e-6)
    assert torch.allclose(store["next", "learned_reward_std"][:50], std, atol=1e-6)
    # Rows beyond the filled part are not touched.
    assert (store["next", "learned_reward"][50:] != mean[:1]).all()


@pytest.mark.parametrize("on_wrap", ["overwrite", "keep"])
def test_relabel_after_the_buffer_wraps(on_wrap):
    model = _model()
    buffer = make_agent_buffer(40, 8, prefill=_rows(10, start=1), on_wrap=on_wrap)
    for i in range(5):
        buffer.extend(_rows(13, start=10 + i))
    assert len(buffer) == 40
    relabel_buffer_(buffer, model, chunk_size=16)
    store = buffer.storage._storage
    mean, _ = _direct(model, store["observation"], store["action"])
    assert torch.allclose(store["next", "learned_reward"], mean, atol=1e-6)
    assert int(store["is_prior"].sum()) == (10 if on_wrap == "keep" else 0)


def test_freeze_prior_keeps_the_pseudo_label():
    model = _model()
    prior = _rows(10, start=1)
    prior["next", "learned_reward"].fill_(0.0)
    buffer = make_agent_buffer(40, 8, prefill=prior)
    buffer.extend(_rows(10, start=2))
    assert relabel_buffer_(buffer, model, freeze_prior=True) == 10
    store = buffer.storage._storage
    assert (store["next", "learned_reward"][:10] == 0.0).all()
    assert (store["next", "learned_reward_std"][:10] == 0.0).all()
    mean, _ = _direct(model, store["observation"][10:20], store["action"][10:20])
    assert torch.allclose(store["next", "learned_reward"][10:20], mean, atol=1e-6)


def test_bf16_relabel_is_close_to_float32():
    model = _model()
    buffer = make_agent_buffer(500, 8)
    buffer.extend(_rows(500))
    relabel_buffer_(buffer, model)
    exact = buffer.storage._storage["next", "learned_reward"].clone()
    relabel_buffer_(buffer, model, bf16=True)
    approx = buffer.storage._storage["next", "learned_reward"]
    assert (approx - exact).abs().max() < 0.05
    assert not torch.equal(approx, exact)


def test_changing_the_true_reward_leaves_the_feedback_sac_loss_unchanged():
    """A missing set_keys would silently turn every feedback run into the oracle."""
    torch.manual_seed(0)
    env = make_env("dmc:pendulum-swingup", seed=0)
    agent = SACAgent(SACConfig(hidden_sizes=(16, 16), batch_size=16), 3, env.action_spec,
                     reward_key="learned_reward")
    batch = _rows(16)
    batch["action"] = batch["action"].clamp(-1, 1)
    torch.manual_seed(1)
    loss_a = agent.loss(batch.clone())
    changed = batch.clone()
    changed["next", "reward"] = changed["next", "reward"] * 100 + 5
    torch.manual_seed(1)
    loss_b = agent.loss(changed)
    assert torch.equal(loss_a["loss_qvalue"], loss_b["loss_qvalue"])
    # ...while the learned reward does move it.
    moved = batch.clone()
    moved["next", "learned_reward"] = moved["next", "learned_reward"] + 5
    torch.manual_seed(1)
    assert not torch.equal(agent.loss(moved)["loss_qvalue"], loss_a["loss_qvalue"])


def test_moving_the_env_leaves_the_reward_model_where_its_owner_put_it():
    # A Collector calls env.to(env_device), which moves every transform; the reward model
    # (trained by the trainer on its own device) must not move with it. A dtype move shows
    # it on a CPU-only machine; the CUDA case is the end-to-end trainer test.
    model = _model()
    env = make_env("dmc:pendulum-swingup")
    env.append_transform(LearnedReward(model))
    env.to("cpu")
    env.transform.to(torch.float64)
    assert {p.dtype for p in model.parameters()} == {torch.float32}
    assert env.rollout(3)["next", "learned_reward"].dtype == torch.float32


def test_relabel_runs_on_the_model_device_for_a_storage_anywhere(device):
    model = _model().to(device)
    buffer = make_agent_buffer(60, 8, prefill=_rows(20, start=1), device=device)
    buffer.extend(_rows(30, start=2))  # CPU rows land on the storage's device
    store = buffer.storage._storage
    assert {v.device for v in store.values(True, True)} == {device}
    assert relabel_buffer_(buffer, model, chunk_size=16) == 50
    mean, _ = _direct(model.cpu(), store["observation"][:50].cpu(), store["action"][:50].cpu())
    torch.testing.assert_close(store["next", "learned_reward"][:50].cpu(), mean)
    # A CPU storage with a model elsewhere: chunks go to the model and come back.
    cpu_buffer = make_agent_buffer(60, 8, prefill=_rows(20, start=1))
    assert relabel_buffer_(cpu_buffer, model.to(device), chunk_size=16) == 20
    assert cpu_buffer.storage._storage["next", "learned_reward"].device.type == "cpu"
    assert buffer.sample()["observation"].device == device
