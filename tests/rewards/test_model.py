"""RewardEnsemble: vectorised members, shapes, per-phase activations, r_min checks, io."""

from __future__ import annotations

import logging
import math

import pytest
import torch
import torch.nn.functional as F
from tensordict import TensorDict

from sdp_torchrl.rewards import RewardEnsemble

OBS, ACT, M = 5, 2, 3


def _loop_reference(model: RewardEnsemble, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
    """Each member separately, with explicit matmuls on its slice of the stacked weights."""
    x = torch.cat([obs, act], -1)
    hidden = {"leaky_relu": lambda v: F.leaky_relu(v, 0.01), "relu": F.relu,
              "tanh": torch.tanh}[model.activation]
    out_act = {"tanh": torch.tanh, "leaky_relu": lambda v: F.leaky_relu(v, 0.01),
               "identity": lambda v: v, "sigmoid": torch.sigmoid}[model.output_activation]
    outs = []
    for m in range(model.num_members):
        h = x
        for i, layer in enumerate(model.layers):
            h = h @ layer.weight[m] + layer.bias[m, 0]
            h = out_act(h) if i == len(model.layers) - 1 else hidden(h)
        outs.append(h[..., 0])
    return torch.stack(outs, -1)


@pytest.fixture
def model() -> RewardEnsemble:
    torch.manual_seed(0)
    return RewardEnsemble(OBS, ACT, num_members=M, hidden_sizes=(16, 16))


@pytest.mark.parametrize("grad", [True, False], ids=["batched-kernels", "cpu-inference"])
@pytest.mark.parametrize("batch", [(7,), (4, 6)])
def test_vectorised_equals_member_loop(model, batch, grad):
    # With autograd on, the batched kernels run; without, the CPU per-member GEMM path.
    obs, act = torch.randn(*batch, OBS), torch.randn(*batch, ACT)
    with torch.set_grad_enabled(grad):
        got = model.member_rewards(obs, act)
    assert got.shape == (*batch, M)
    assert got.requires_grad is grad
    with torch.no_grad():
        torch.testing.assert_close(got, _loop_reference(model, obs, act))


def test_cpu_inference_paths_agree(model):
    obs, act = torch.randn(300, OBS), torch.randn(300, ACT)
    with torch.no_grad():
        per_member = model.member_rewards(obs, act)
        model.cpu_inference_per_member = False
        batched = model.member_rewards(obs, act)
    torch.testing.assert_close(per_member, batched)


def test_a_single_row_takes_the_batched_kernels(model, monkeypatch):
    # An env step's label is one row: the per-member loop is slower for it.
    obs, act = torch.randn(1, OBS), torch.randn(1, ACT)
    with torch.no_grad():
        model.cpu_inference_per_member = False
        batched = model.member_rewards(obs, act)
        model.cpu_inference_per_member = True
        monkeypatch.setattr(model, "_per_member_chain",
                            lambda x: pytest.fail("one row ran the per-member loop"))
        assert torch.equal(model.member_rewards(obs, act), batched)
        monkeypatch.undo()
        # The two paths agree to float rounding (not bit for bit: the kernels sum in
        # different orders).
        torch.testing.assert_close(
            model._per_member_chain(torch.cat([obs, act], -1)).squeeze(-1).T, batched)


@pytest.mark.parametrize("batch", [(7,), (4, 6)])
def test_forward_writes_mean_std_members(model, batch):
    td = TensorDict(observation=torch.randn(*batch, OBS), action=torch.randn(*batch, ACT),
                    batch_size=batch)
    out = model(td)
    members = _loop_reference(model, td["observation"], td["action"])
    assert out["learned_reward"].shape == (*batch, 1)
    assert out["learned_reward_std"].shape == (*batch, 1)
    torch.testing.assert_close(out["learned_reward_members"], members)
    torch.testing.assert_close(out["learned_reward"], members.mean(-1, keepdim=True))
    # Population std (unbiased=False), by hand.
    var = ((members - members.mean(-1, keepdim=True)) ** 2).mean(-1, keepdim=True)
    torch.testing.assert_close(out["learned_reward_std"], var.sqrt())


def test_members_differ_at_init(model):
    w = model.layers[0].weight
    assert not torch.allclose(w[0], w[1])
    bound = 1 / math.sqrt(OBS + ACT)
    assert w.abs().max() <= bound and w.abs().max() > 0.5 * bound


def test_custom_keys_and_fewer_out_keys():
    model = RewardEnsemble(OBS, ACT, hidden_sizes=(8,), in_keys=["obs", ("agent", "act")],
                           out_keys=[("next", "r_hat")])
    td = TensorDict(obs=torch.randn(3, OBS), agent=TensorDict(act=torch.randn(3, ACT),
                                                             batch_size=[3]), batch_size=[3])
    out = model(td)
    assert out["next", "r_hat"].shape == (3, 1)
    assert "learned_reward_std" not in out.keys()


def test_wrong_inputs_raise(model):
    with pytest.raises(ValueError, match="expected observation"):
        model.member_rewards(torch.randn(2, OBS + 1), torch.randn(2, ACT))
    with pytest.raises(KeyError, match="action"):
        model(TensorDict(observation=torch.randn(2, OBS), batch_size=[2]))


def test_activation_swap_keeps_weights_and_logs(model, caplog):
    obs, act = torch.randn(10, OBS), torch.randn(10, ACT)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    tanh_out = model.member_rewards(obs, act)
    assert tanh_out.abs().max() < 1
    with caplog.at_level(logging.INFO, logger="sdp_torchrl.rewards"):
        model.set_output_activation("identity", reason="feedback phase")
    pre = model.member_rewards(obs, act)
    # Same weights: tanh output is tanh of the identity output.
    torch.testing.assert_close(tanh_out, torch.tanh(pre))
    model.set_output_activation("leaky_relu", reason="test")
    torch.testing.assert_close(model.member_rewards(obs, act), F.leaky_relu(pre, 0.01))
    for k, v in model.state_dict().items():
        assert torch.equal(v, before[k])
    assert model.output_activation == "leaky_relu"
    assert model.activation_history == [("init", "tanh"), ("feedback phase", "identity"),
                                        ("test", "leaky_relu")]
    msgs = [r.getMessage() for r in caplog.records if r.name == "sdp_torchrl.rewards"]
    assert any("tanh -> identity" in m and "feedback phase" in m for m in msgs)
    assert all(r.levelno == logging.INFO for r in caplog.records)


def test_unknown_activation_raises(model):
    with pytest.raises(ValueError, match="Unknown output activation"):
        model.set_output_activation("softmax")
    assert model.output_activation == "tanh"


def test_output_range(model):
    assert model.output_range() == (-1.0, 1.0)
    assert model.output_range("sigmoid") == (0.0, 1.0)
    assert model.output_range("leaky_relu") == (-math.inf, math.inf)
    assert model.output_range("identity") == (-math.inf, math.inf)


def test_check_r_min(model):
    model.check_r_min(0.0)  # the paper's setting: fine with tanh
    model.check_r_min(-0.99)
    with pytest.raises(ValueError, match=r"r_min=-1 is outside the open range \(-1, 1\) of the tanh"):
        model.check_r_min(-1.0)
    with pytest.raises(ValueError, match="outside"):
        model.check_r_min(1.5)
    with pytest.raises(ValueError, match="sigmoid"):
        model.check_r_min(0.0, name="sigmoid")
    model.set_output_activation("leaky_relu")
    model.check_r_min(-1.0)
    with pytest.raises(ValueError):
        model.check_r_min(math.nan)


def test_zero_init_gives_zero_output(model):
    obs, act = torch.randn(4, 3, OBS), torch.randn(4, 3, ACT)
    assert model.member_rewards(obs, act).abs().sum() > 0
    model.zero_init_()
    assert torch.equal(model.member_rewards(obs, act), torch.zeros(4, 3, M))
    assert all(torch.count_nonzero(p) == 0 for p in model.parameters())


def test_save_load_round_trip(model, tmp_path):
    model.set_output_activation("leaky_relu", reason="feedback")
    path = tmp_path / "rm.pt"
    model.save(path)
    loaded = RewardEnsemble.load(path)
    assert loaded.output_activation == "leaky_relu"
    assert loaded.activation_history == [("init", "tanh"), ("feedback", "leaky_relu")]
    assert loaded.hidden_sizes == (16, 16) and loaded.num_members == M
    obs, act = torch.randn(6, OBS), torch.randn(6, ACT)
    torch.testing.assert_close(loaded.member_rewards(obs, act), model.member_rewards(obs, act))


def test_single_member_std_is_zero():
    model = RewardEnsemble(OBS, ACT, num_members=1, hidden_sizes=(4,))
    td = model(TensorDict(observation=torch.randn(3, OBS), action=torch.randn(3, ACT),
                          batch_size=[3]))
    assert torch.equal(td["learned_reward_std"], torch.zeros(3, 1))


def test_ensemble_mean_std_matches_torch():
    from sdp_torchrl.rewards._model import ensemble_mean_std
    members = torch.randn(3, 50)
    mean, std = ensemble_mean_std(members)
    torch.testing.assert_close(mean, members.mean(0))
    torch.testing.assert_close(std, members.std(0, unbiased=False))


def test_weights_are_built_on_the_requested_device_and_load_onto_another(device, tmp_path):
    model = RewardEnsemble(OBS, ACT, hidden_sizes=(8,), device=device)
    assert model.device == device
    assert {p.device for p in model.parameters()} == {device}
    obs, act = torch.randn(4, OBS, device=device), torch.randn(4, ACT, device=device)
    assert model.member_rewards(obs, act).device == device
    model.save(tmp_path / "rm.pt")
    # Whatever it was saved from, the model is rebuilt where map_location says.
    on_cpu = RewardEnsemble.load(tmp_path / "rm.pt", map_location="cpu")
    assert {p.device for p in on_cpu.parameters()} == {torch.device("cpu")}
    back = RewardEnsemble.load(tmp_path / "rm.pt", map_location=device)
    assert {p.device for p in back.parameters()} == {device}
    torch.testing.assert_close(back.member_rewards(obs, act), model.member_rewards(obs, act))


def test_per_member_rewards_score_each_members_own_rows():
    model = RewardEnsemble(obs_dim=3, action_dim=2, hidden_sizes=(8, 8), num_members=3)
    obs, act = torch.randn(3, 4, 5, 3), torch.randn(3, 4, 5, 2)
    out = model.member_rewards(obs, act, per_member=True)
    assert out.shape == (4, 5, 3)
    for m in range(3):
        torch.testing.assert_close(out[..., m], model.member_rewards(obs[m], act[m])[..., m])
    with pytest.raises(ValueError, match="members=3"):
        model.member_rewards(obs[:2], act[:2], per_member=True)


def _standardised_pair():
    torch.manual_seed(0)
    model = RewardEnsemble(3, 2, num_members=2, hidden_sizes=(8, 8))
    raw = RewardEnsemble(3, 2, num_members=2, hidden_sizes=(8, 8))
    raw.load_state_dict(model.state_dict())  # same weights, inputs left raw
    obs = torch.randn(40, 3) * torch.tensor([0.1, 1.0, 20.0]) + 5.0
    act = torch.rand(40, 2) * 2 - 1
    model.set_input_standardization(obs, act)
    return model, raw, obs, act


def test_standardised_inputs_equal_the_raw_model_on_hand_standardised_inputs():
    model, raw, obs, act = _standardised_pair()
    x = torch.cat([obs, act], -1)
    z = (x - x.mean(0)) / x.std(0)
    zo, za = z[:, :3], z[:, 3:]
    with torch.no_grad():  # the CPU per-member inference path
        torch.testing.assert_close(model.member_rewards(obs, act), raw.member_rewards(zo, za))
    # The training paths: the batched kernels, shared and one batch per member.
    torch.testing.assert_close(model.member_rewards(obs, act), raw.member_rewards(zo, za))
    stacked = lambda t: torch.stack([t, t.flip(0)])  # noqa: E731
    torch.testing.assert_close(model.member_rewards(stacked(obs), stacked(act), per_member=True),
                               raw.member_rewards(stacked(zo), stacked(za), per_member=True))


def test_the_standardisation_travels_in_the_state_dict_and_old_state_dicts_load_as_raw(tmp_path):
    model, raw, obs, act = _standardised_pair()
    model.save(tmp_path / "m.pt")
    loaded = RewardEnsemble.load(tmp_path / "m.pt")
    torch.testing.assert_close(loaded.member_rewards(obs, act), model.member_rewards(obs, act))
    old = {k: v for k, v in raw.state_dict().items() if not k.startswith("input_")}
    again = RewardEnsemble(3, 2, num_members=2, hidden_sizes=(8, 8))
    again.set_input_standardization(obs, act)
    again.load_state_dict(old)  # a checkpoint written before standardisation existed
    torch.testing.assert_close(again.member_rewards(obs, act), raw.member_rewards(obs, act))


@pytest.mark.parametrize("rows, match", [
    ((torch.randn(1, 3), torch.randn(1, 2)), "at least 2 finite rows"),
    ((torch.full((4, 3), float("nan")), torch.randn(4, 2)), "12 non-finite"),
    ((torch.randn(4, 2), torch.randn(4, 2)), "expected observation"),
    ((torch.randn(4, 1, 3), torch.randn(4, 1, 2)), "expected rows"),
])
def test_bad_standardisation_rows_are_refused_by_name(rows, match):
    with pytest.raises(ValueError, match=match):
        RewardEnsemble(3, 2).set_input_standardization(*rows)


def test_a_constant_input_dimension_is_divided_by_the_floor_not_zero():
    obs, act = torch.randn(10, 3), torch.zeros(10, 2)
    model = RewardEnsemble(3, 2)
    model.set_input_standardization(obs, act, min_scale=0.5)
    assert torch.equal(model.input_scale[3:], torch.full((2,), 0.5))
    assert torch.isfinite(model.member_rewards(obs, act)).all()
