"""Where a cartpole preference run's agent went, and what its learned reward paid there.

    python experiments/tools/reward_coverage.py <run_dir> [<run_dir> ...]

The swing-up plateau (returns near 130-200) is the pole spun through the top. This tool
asks whether a run's plateau is the learned reward's answer on data it was fitted to, or
its extrapolation to states that no label and no prior row shows. For each finished run
(its last checkpoint: ``checkpoint/state.pt`` and ``checkpoint/buffer``, and its feedback
store) it prints:

- the angular speeds |ω| each source of the reward's training covers: the r_min-labelled
  prior rows (SDP's sub-optimal data; a baseline has none) and each session's labelled
  segments;
- per window of the buffer's rows after the prior rows, oldest first (a baseline keeps no
  prior rows: its first rows are its random steps): mean |ω|, the share of rows with
  the pole held up (cos θ > 0.9 and |ω| < 2 rad/s, as ``queried_segments.py``), the true
  reward and the final model's reward (ensemble mean);
- the final model's reward on a grid of pole angle × |ω| at the cart's typical offset;
- the labels whose segments show a held pole (by index in the store's training set, with
  the query id): each segment's mean |ω|, which one the teacher preferred, and each one's
  learned return under the final model.

The rows and rewards are the run's own; the final model labels every row (the buffer's
stored labels are the last relabel's, the same model). docs/results.md reads its output
for the cartpole runs that stayed on the plateau.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
import yaml
from queried_segments import is_held, labels_by_session
from tensordict import TensorDict

from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import load_checkpoint


def load_reward_model(run_dir: str | Path) -> RewardEnsemble:
    """The reward ensemble of a run's last checkpoint (``checkpoint/state.pt``), built with
    the sizes its ``config.yaml`` records."""
    run_dir = Path(run_dir)
    fb = yaml.safe_load((run_dir / "config.yaml").read_text())["resolved_feedback"]
    reward_model = fb.get("reward_model", fb)  # runs written before FeedbackConfig's groups: flat
    state = load_checkpoint(run_dir / "checkpoint" / "state.pt")
    model = RewardEnsemble(5, 1, num_members=reward_model["num_members"],
                           hidden_sizes=tuple(reward_model["hidden_sizes"]),
                           output_activation=state["reward_activation"])
    model.load_state_dict(state["reward_model"])
    return model


WINDOW = 20_000
PREFERS = {0.0: "σ0", 0.5: "equal", 1.0: "σ1"}  # a preference label: 1 = segment_1 preferred
SPEEDS = (0.0, 5.0, 10.0, 20.0, 40.0)
ANGLES = {"upright": (1.0, 0.0), "horizontal": (0.0, 1.0), "hanging": (-1.0, 0.0)}


def _rows(run_dir: Path) -> TensorDict:
    """The checkpointed buffer's written rows, oldest first (a run's buffer never wraps)."""
    buffer = run_dir / "checkpoint" / "buffer"
    rows = TensorDict.load_memmap(buffer / "storage")
    meta = buffer / "storage" / "storage_metadata.json"
    written = (json.loads(meta.read_text())["len"] if meta.exists()
               else json.loads((buffer / "writer" / "metadata.json").read_text())["write_count"])
    return rows[: min(int(written), rows.shape[0])]


def _reward(model, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        return model.member_rewards(obs, act).mean(-1)


NEEDS = ("config.yaml", "checkpoint/state.pt", "checkpoint/buffer/storage", "feedback/answers.jsonl")


def coverage(run_dir: str | Path) -> str:
    """The Markdown report of one run."""
    run_dir = Path(run_dir)
    missing = [name for name in NEEDS if not (run_dir / name).exists()]
    if missing:  # FeedbackStore would create an empty store inside a finished run's folder
        sys.exit(f"{run_dir} is not a finished cartpole preference run with a checkpoint: "
                 f"{', '.join(missing)} missing.")
    model = load_reward_model(run_dir)
    rows = _rows(run_dir)
    obs, act = rows["observation"], rows["action"]
    prior = rows["is_prior"].reshape(-1)
    speed = obs[:, 4].abs()
    lines = [f"### `{run_dir}`", "", "| reward's training source | rows or labels | abs ω p99 | abs ω max |",
             "|---|---|---|---|"]
    if prior.any():
        lines.append(f"| prior rows at r_min | {int(prior.sum())} | "
                     f"{float(torch.quantile(speed[prior], 0.99)):.1f} | {float(speed[prior].max()):.1f} |")
    labels, sessions = labels_by_session(run_dir)
    if not len(labels):
        sys.exit(f"{run_dir}/feedback holds no preference labels.")
    seg_obs = torch.stack([labels[f"segment_{k}", "observation"] for k in (0, 1)])  # [2, N, T, 5]
    for s in sessions.unique().tolist():
        w = seg_obs[:, sessions == s, :, 4].abs().reshape(-1)
        lines.append(f"| session {s} labels | {int((sessions == s).sum())} | "
                     f"{float(torch.quantile(w, 0.99)):.1f} | {float(w.max()):.1f} |")

    online = torch.nonzero(~prior).reshape(-1)
    learned = _reward(model, obs, act)
    true = rows["next", "reward"].reshape(-1)
    lines += ["", "| buffer rows after the prior rows (a baseline's first are its random steps) | "
              "mean abs ω | held share | true reward | learned reward |",
              "|---|---|---|---|---|"]
    for start in range(0, len(online), WINDOW):
        i = online[start:start + WINDOW]
        lines.append(f"| {start // 1000}k-{(start + len(i)) // 1000}k | {float(speed[i].mean()):.1f} | "
                     f"{float(is_held(obs[i]).float().mean()):.3f} | {float(true[i].mean()):.3f} | "
                     f"{float(learned[i].mean()):.3f} |")

    cart = float(obs[online[-WINDOW:], 0].abs().mean())
    lines += ["", f"Final model, ensemble mean, cart at x = {cart:.2f} (the mean |x| of the last "
              f"{WINDOW // 1000}k rows), "
              "still cart, action 0:", "",
              "| pole | " + " | ".join(f"abs ω = {w:g}" for w in SPEEDS) + " |",
              "|---|" + "---|" * len(SPEEDS)]
    for name, (cos, sin) in ANGLES.items():
        grid = torch.tensor([[cart, cos, sin, 0.0, w] for w in SPEEDS])
        values = _reward(model, grid, torch.zeros(len(SPEEDS), 1))
        lines.append(f"| {name} | " + " | ".join(f"{v:+.2f}" for v in values.tolist()) + " |")

    held = is_held(seg_obs).sum(-1)  # [2, N]
    shown = torch.nonzero(held.max(0).values > 0).reshape(-1)
    seg_act = torch.stack([labels[f"segment_{k}", "action"] for k in (0, 1)])
    returns = _reward(model, seg_obs.reshape(-1, 5), seg_act.reshape(-1, seg_act.shape[-1]))
    returns = returns.reshape(seg_obs.shape[:3]).sum(-1)  # [2, N]
    true_returns = torch.stack([labels[f"segment_{k}", "reward"] for k in (0, 1)]).sum((-1, -2))
    mean_speed = seg_obs[..., 4].abs().mean(-1)  # [2, N]
    lines += ["", "| label index (query id) with a held pole | session | steps held (σ0, σ1) | "
              "mean abs ω (σ0, σ1) | teacher prefers | true returns | learned returns |",
              "|---|---|---|---|---|---|---|"]
    for n in shown.tolist():
        lines.append(f"| {n} ({int(labels['query_id'][n])}) | {int(sessions[n])} | "
                     f"{int(held[0, n])}, {int(held[1, n])} | "
                     f"{float(mean_speed[0, n]):.1f}, {float(mean_speed[1, n]):.1f} | "
                     f"{PREFERS[float(labels['label'][n])]} | {float(true_returns[0, n]):.1f}, "
                     f"{float(true_returns[1, n]):.1f} | {float(returns[0, n]):.1f}, "
                     f"{float(returns[1, n]):.1f} |")
    if not len(shown):
        lines.append("| (none) | | | | | | |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path, help="finished cartpole preference runs")
    torch.set_num_threads(1)
    for run_dir in parser.parse_args().run_dirs:
        print(coverage(run_dir))


if __name__ == "__main__":
    main()
