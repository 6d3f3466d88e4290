"""The queried-segment diagnostic counts, per session, the true returns and the steps with
the pole up and held in a run's stored queries."""

import runpy
from pathlib import Path

import torch
from tensordict import TensorDict

from sdp_torchrl.feedback import FeedbackStore

ROOT = Path(__file__).resolve().parents[2]


def segment(cos, speed, reward):
    """A 4-step segment batch [1, 4] with pole cos θ and angular speed per step."""
    obs = torch.zeros(1, 4, 5)
    obs[0, :, 1], obs[0, :, 4] = torch.tensor(cos), torch.tensor(speed)
    return TensorDict({"observation": obs, "action": torch.zeros(1, 4, 1),
                       "reward": torch.tensor(reward).view(1, 4, 1)}, batch_size=[1, 4])


def test_sessions_count_returns_and_up_and_held_steps(tmp_path):
    diag = runpy.run_path(str(ROOT / "experiments" / "tools" / "queried_segments.py"),
                          run_name="queried")
    with FeedbackStore(tmp_path / "feedback") as store:
        hanging = segment([-1.0] * 4, [0.0] * 4, [0.0] * 4)
        # Two up steps, one of them held (slow); true return 1.5.
        swinging = segment([0.95, 0.95, 0.0, -1.0], [1.0, 5.0, 5.0, 5.0], [1.0, 0.5, 0.0, 0.0])
        for session, pair in ((1, (hanging, hanging)), (2, (hanging, swinging))):
            query = TensorDict({"segment_0": pair[0], "segment_1": pair[1]}, batch_size=[1])
            ids = store.add_queries(query, env_step=session * 10, session=session, kind="preference")
            store.record(ids[0], {"label": 1.0}, teacher="oracle", time_taken_s=0.0)
    rows = diag["session_stats"](tmp_path)
    assert [r["session"] for r in rows] == [1, 2]
    assert rows[0] == {"session": 1, "labels": 1, "mean_return": 0.0, "best_return": 0.0,
                       "most_up": 0, "most_held": 0}
    assert rows[1]["best_return"] == 1.5 and rows[1]["mean_return"] == 0.75
    assert (rows[1]["most_up"], rows[1]["most_held"]) == (2, 1)
    assert "| 2 | 1 | 0.8 | 1.5 | 2 | 1 |" in diag["table"]([tmp_path])
