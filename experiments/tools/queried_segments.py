"""What the teacher was shown: per session, the true returns of a cartpole run's queried
segments and how long the pole was up, and held up, in them.

    python experiments/tools/queried_segments.py <run_dir> [<run_dir> ...]

Reads each run's feedback store (``<run_dir>/feedback``, which keeps every queried segment
with its true reward, for diagnostics only). An observation of ``dmc:cartpole-swingup`` is
(cart position, cos θ, sin θ, cart velocity, angular velocity); a step is "up" when
cos θ > 0.9 and "held" when, in addition, |angular velocity| < 2 rad/s. A reward can only
learn to pay for a held pole if some labelled segment shows one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from sdp_torchrl.feedback import FeedbackStore

UP_COS, HELD_SPEED = 0.9, 2.0


def labels_by_session(run_dir: str | Path):
    """A run's preference labels (the store's training set) and each one's session."""
    with FeedbackStore(Path(run_dir) / "feedback") as store:
        data = store.training_set("preference")
        session_of = {a["query_id"]: a["session"] for a in store.answers()}
    return data, torch.tensor([session_of[int(i)] for i in data.get("query_id")], dtype=torch.long)


def is_held(obs: torch.Tensor) -> torch.Tensor:
    """Whether each observation shows the pole held up: up and slow."""
    return (obs[..., 1] > UP_COS) & (obs[..., 4].abs() < HELD_SPEED)


def session_stats(run_dir: str | Path) -> list[dict[str, float]]:
    """One row per session: its labels, the segments' mean and best true return (of 50
    steps), and the most up and held steps in one segment."""
    data, sessions = labels_by_session(run_dir)
    segments = [data.get(f"segment_{k}") for k in (0, 1)]
    returns = torch.cat([s.get("reward").squeeze(-1).sum(-1) for s in segments])
    obs = torch.cat([s.get("observation") for s in segments])
    up = obs[..., 1] > UP_COS
    held = is_held(obs)
    rows = []
    for session in sessions.unique().tolist():
        pick = torch.cat([sessions, sessions]) == session
        rows.append({"session": session, "labels": int(pick.sum()) // 2,
                     "mean_return": float(returns[pick].mean()),
                     "best_return": float(returns[pick].max()),
                     "most_up": int(up[pick].sum(-1).max()),
                     "most_held": int(held[pick].sum(-1).max())})
    return rows


def table(run_dirs: list[str | Path]) -> str:
    lines = ["| run | session | labels | mean true return | best | most steps up | most steps held |",
             "|---|---|---|---|---|---|---|"]
    for run_dir in run_dirs:
        for r in session_stats(run_dir):
            lines.append(f"| {run_dir} | {r['session']} | {r['labels']} | {r['mean_return']:.1f} | "
                         f"{r['best_return']:.1f} | {r['most_up']} | {r['most_held']} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path)
    print(table(parser.parse_args().run_dirs))


if __name__ == "__main__":
    main()
