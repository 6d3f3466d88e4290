"""What a cartpole run's learned reward prefers: r̂ of hand-made states, per ensemble member.

    python experiments/diagnostics/probe_cartpole_reward.py runs/.../sdp+pebble/seed0 runs/.../pebble/seed0

The swing-up plateau (returns near 130-180) is the pole spinning through the top, never
held there. A learned reward that ranks "upright, spinning" above "upright, still" pays
the agent to stay on it: this probe shows which one a run's final reward model (its
``checkpoint/state.pt``) prefers. An observation of ``dmc:cartpole-swingup`` is
(cart position, cos θ, sin θ, cart velocity, angular velocity); θ = 0 is upright; the
action is 0 in every probe.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
import yaml

from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import load_checkpoint

STATES: dict[str, list[float]] = {
    "upright, still": [0.0, 1.0, 0.0, 0.0, 0.0],
    "upright, still, cart at 1": [1.0, 1.0, 0.0, 0.0, 0.0],
    "upright, spinning 5 rad/s": [0.0, 1.0, 0.0, 0.0, 5.0],
    "upright, spinning 10 rad/s": [0.0, 1.0, 0.0, 0.0, 10.0],
    # The plateau's agents spin at 22-33 rad/s (results/archive/effect_bisection/reward_coverage.md).
    "upright, spinning 30 rad/s": [0.0, 1.0, 0.0, 0.0, 30.0],
    "hanging, spinning 30 rad/s": [0.0, -1.0, 0.0, 0.0, 30.0],
    "horizontal, still": [0.0, 0.0, 1.0, 0.0, 0.0],
    "hanging, still": [0.0, -1.0, 0.0, 0.0, 0.0],
    "hanging, spinning 5 rad/s": [0.0, -1.0, 0.0, 0.0, 5.0],
}


def load_reward_model(run_dir: str | Path) -> RewardEnsemble:
    """The reward ensemble of a cartpole run's last checkpoint (``checkpoint/state.pt``)."""
    run_dir = Path(run_dir)
    fb = yaml.safe_load((run_dir / "config.yaml").read_text())["resolved_feedback"]
    reward_model = fb.get("reward_model", fb)  # runs written before FeedbackConfig's groups: flat
    state = load_checkpoint(run_dir / "checkpoint" / "state.pt")
    model = RewardEnsemble(5, 1, num_members=reward_model["num_members"],
                           hidden_sizes=tuple(reward_model["hidden_sizes"]),
                           output_activation=state["reward_activation"])
    model.load_state_dict(state["reward_model"])
    return model


def probe(run_dir: str | Path) -> dict[str, list[float]]:
    """Each probe state's reward under each member of the run's last checkpointed model."""
    model = load_reward_model(run_dir)
    obs = torch.tensor(list(STATES.values()))
    with torch.no_grad():
        rewards = model.member_rewards(obs, torch.zeros(len(obs), 1))
    return {name: row.tolist() for name, row in zip(STATES, rewards, strict=True)}


def table(run_dirs: list[str | Path]) -> str:
    """A Markdown table: one row per probe state, one column per run (members' r̂)."""
    probes = [probe(d) for d in run_dirs]
    lines = ["| state | " + " | ".join(str(d) for d in run_dirs) + " |",
             "|---|" + "---|" * len(run_dirs)]
    for name in STATES:
        cells = [" ".join(f"{v:+.2f}" for v in p[name]) for p in probes]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path)
    print(table(parser.parse_args().run_dirs))


if __name__ == "__main__":
    main()
