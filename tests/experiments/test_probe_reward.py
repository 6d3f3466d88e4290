"""The cartpole reward probe reads a run's checkpointed model and evaluates the states."""

import runpy
from pathlib import Path

import pytest
import torch
import yaml

from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import save_checkpoint

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("resolved", [
    {"reward_model": {"num_members": 2, "hidden_sizes": [8]}},
    {"num_members": 2, "hidden_sizes": [8]},  # a run written before FeedbackConfig's groups
])
def test_the_probe_gives_each_members_reward_of_each_state(tmp_path, resolved):
    probe = runpy.run_path(str(ROOT / "experiments" / "diagnostics" / "probe_cartpole_reward.py"), run_name="probe")
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1, num_members=2, hidden_sizes=(8,), output_activation="tanh")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"resolved_feedback": resolved}))
    (tmp_path / "checkpoint").mkdir()
    save_checkpoint(tmp_path / "checkpoint" / "state.pt",
                    {"reward_model": model.state_dict(), "reward_activation": "tanh"})
    got = probe["probe"](tmp_path)
    upright = torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0]])
    with torch.no_grad():
        expected = model.member_rewards(upright, torch.zeros(1, 1))[0].tolist()
    assert got["upright, still"] == pytest.approx(expected, abs=1e-5)
    assert len(got) == len(probe["STATES"])
    text = probe["table"]([tmp_path])
    assert f"| upright, still | {expected[0]:+.2f} {expected[1]:+.2f} |" in text
