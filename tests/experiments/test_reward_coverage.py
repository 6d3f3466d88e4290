"""The reward-coverage diagnostic reads a run's checkpointed model, buffer and labels, and
reports the angular speeds each training source covers, the rows' true and learned rewards,
and the learned returns of the labels that show a held pole."""

import json
import sys
from pathlib import Path

import pytest
import torch
import yaml
from tensordict import TensorDict

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import save_checkpoint

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "tools"))
import reward_coverage  # noqa: E402


def _segment(cos: float, speed: float, steps: int = 4) -> TensorDict:
    obs = torch.zeros(1, steps, 5)
    obs[..., 1], obs[..., 4] = cos, speed
    return TensorDict({"observation": obs, "action": torch.zeros(1, steps, 1),
                       "reward": torch.full((1, steps, 1), float(cos > 0.9))}, batch_size=[1, steps])


@pytest.fixture(params=["storage_metadata", "writer_metadata"])
def run(tmp_path, request):
    torch.manual_seed(0)
    model = RewardEnsemble(5, 1, num_members=2, hidden_sizes=(8,), output_activation="tanh")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(
        {"resolved_feedback": {"reward_model": {"num_members": 2, "hidden_sizes": [8]}}}))
    (tmp_path / "checkpoint").mkdir()
    save_checkpoint(tmp_path / "checkpoint" / "state.pt",
                    {"reward_model": model.state_dict(), "reward_activation": "tanh"})
    # 10 prior rows spinning at 1..10 rad/s, 6 online rows, 4 unwritten rows of the storage.
    obs = torch.zeros(20, 5)
    obs[:, 1] = 1.0
    obs[:10, 4] = torch.arange(1.0, 11.0)
    obs[10:16, 4] = torch.tensor([0.5, 1.0, 30.0, 30.0, 30.0, 30.0])
    rows = TensorDict({"observation": obs, "action": torch.zeros(20, 1),
                       "is_prior": (torch.arange(20) < 10).unsqueeze(-1),
                       "next": {"reward": torch.linspace(0, 1, 20).unsqueeze(-1)}}, batch_size=[20])
    buffer = tmp_path / "checkpoint" / "buffer"
    rows.memmap(buffer / "storage")
    (buffer / "writer").mkdir()
    if request.param == "storage_metadata":  # a checkpoint's: the row count, the writer's ignored
        (buffer / "storage" / "storage_metadata.json").write_text(json.dumps({"len": 16}))
        (buffer / "writer" / "metadata.json").write_text(json.dumps({"cursor": 0, "write_count": 20}))
    else:  # no storage metadata: the writer's count
        (buffer / "writer" / "metadata.json").write_text(json.dumps({"cursor": 16, "write_count": 16}))
    with FeedbackStore(tmp_path / "feedback") as store:
        # The held segment (slow and upright) loses to a spinning one in the label.
        query = TensorDict({"segment_0": _segment(1.0, 0.0), "segment_1": _segment(-1.0, 40.0)},
                           batch_size=[1])
        ids = store.add_queries(query, env_step=10, session=1, kind="preference")
        store.record(ids[0], {"label": 1.0}, teacher="oracle", time_taken_s=0.0)
    return tmp_path, model, rows[:16]


def test_the_report_recomputes_coverage_rewards_and_the_held_labels(run):
    run_dir, model, rows = run
    text = reward_coverage.coverage(run_dir)
    prior_speed = torch.arange(1.0, 11.0)
    assert f"| prior rows at r_min | 10 | {float(torch.quantile(prior_speed, 0.99)):.1f} | 10.0 |" in text
    assert "| session 1 labels | 1 | " in text and "| 40.0 |" in text
    online = rows[10:]
    with torch.no_grad():
        learned = model.member_rewards(online["observation"], online["action"]).mean(-1)
        held = model.member_rewards(torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0]]), torch.zeros(1, 1)).mean()
        spun = model.member_rewards(torch.tensor([[0.0, -1.0, 0.0, 0.0, 40.0]]), torch.zeros(1, 1)).mean()
    speed = float(online["observation"][:, 4].abs().mean())
    true = float(online["next", "reward"].mean())
    # Two of the six online rows are held (upright, |ω| < 2); the unwritten rows are not read.
    assert f"| 0k-0k | {speed:.1f} | 0.333 | {true:.3f} | {float(learned.mean()):.3f} |" in text
    assert (f"| 0 (0) | 1 | 4, 0 | 0.0, 40.0 | σ1 | 4.0, 0.0 | {4 * float(held):.1f}, {4 * float(spun):.1f} |"
            in text)


def test_an_equal_label_is_shown_as_equal(run):
    run_dir, _, _ = run
    with FeedbackStore(run_dir / "feedback") as store:
        query = TensorDict({"segment_0": _segment(1.0, 0.0), "segment_1": _segment(1.0, 0.0)},
                           batch_size=[1])
        ids = store.add_queries(query, env_step=20, session=2, kind="preference")
        store.record(ids[0], {"label": 0.5}, teacher="equal", time_taken_s=0.0)
    assert "| 1 (1) | 2 | 4, 4 | 0.0, 0.0 | equal |" in reward_coverage.coverage(run_dir)


def test_a_folder_without_a_checkpoint_is_refused_by_name(tmp_path):
    with pytest.raises(SystemExit, match="checkpoint/state.pt"):
        reward_coverage.coverage(tmp_path)
    assert not (tmp_path / "feedback").exists()  # nothing written into the folder
