"""The appendix's non-learning-curve figures for one task, from a short SDP start.

    python experiments/figures.py --env dmc:walker-walk --feedback scalar       # cpu preset
    python experiments/figures.py --env dmc:cartpole-swingup --random-steps 5000 \\
        --agent-update-steps 2000 --out results/archive/figures
    python experiments/figures.py --paper-tasks                     # the paper's four tasks
    python experiments/figures.py --paper-tasks --scale paper --random-steps 50000 \\
        --unsup-steps 9000 --out results/archive/figures/paper

Runs the first phases of SDP (random steps, optional unsupervised exploration, reward
pre-training, the agent update phase) with the presets of ``--scale`` (cpu by default) and
writes, under ``<out>/<task>/``:

- ``true_reward_random.png``: the true reward of the random-policy data, ``r_min`` marked
  (``fig:true_reward_random_data``);
- ``reward_weights.png``: the reward model's weights per layer after pre-training
  (``fig:SDP_model_weights``);
- ``state_distributions.png``: states of deterministic policy rollouts before the agent
  update phase (the policy is that of the end of pre-training: pre-training does not touch
  the agent) and after it (``fig:changing_state_distr``);
- ``figures.json``: the numbers drawn, and the command.

``--paper-tasks`` draws them for each task of :data:`PAPER_TASKS` in turn: the paper's
figures are walker-walk, cheetah-run and quadruped-walk for the true reward, walker-walk
(scalar feedback) for the weights, and door-open (preferences) for the state distributions.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.analysis import (
    plot_state_distributions,
    plot_true_reward_distribution,
    plot_weight_histograms,
)
from sdp_torchrl.data import PRIOR_KEY
from sdp_torchrl.loop import HumanInTheLoopTrainer, feedback_preset
from sdp_torchrl.recipes import slug
from sdp_torchrl.training import RunLogger

ROOT = Path(__file__).resolve().parents[1]


def _shown(path: str | Path) -> str:
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


# The tasks of the appendix figures and the feedback of the run each comes from; the true
# reward of random data does not depend on the feedback (preferences are chosen for it).
PAPER_TASKS = {
    "dmc:walker-walk": "scalar",  # fig:true_reward_random_data, fig:SDP_model_weights
    "dmc:cheetah-run": "preference",  # fig:true_reward_random_data
    "dmc:quadruped-walk": "preference",  # fig:true_reward_random_data
    "metaworld:door-open": "preference",  # fig:changing_state_distr
}


@torch.no_grad()
def rollout_states(trainer: HumanInTheLoopTrainer, episodes: int, max_steps: int) -> torch.Tensor:
    """Observations of ``episodes`` deterministic rollouts of the trainer's actor."""
    steps = min(max_steps, trainer.task.episode_length)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        trajs = [trainer.eval_env.rollout(steps, trainer.agent.actor, break_when_any_done=True)
                 for _ in range(episodes)]
    return torch.cat([t.get("observation").reshape(-1, t.get("observation").shape[-1])
                      for t in trajs])


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="dmc:cartpole-swingup")
    parser.add_argument("--feedback", default="preference", choices=["preference", "scalar"])
    parser.add_argument("--paper-tasks", action="store_true",
                        help="each task of PAPER_TASKS with its feedback, in place of --env")
    parser.add_argument("--scale", default="cpu", choices=["cpu", "paper"],
                        help="the reward-model and SAC presets' scale")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--random-steps", type=int, default=10_000)
    parser.add_argument("--unsup-steps", type=int, default=0)
    parser.add_argument("--agent-update-steps", type=int, default=None,
                        help="default: the preset's feedback frequency (the paper's choice)")
    parser.add_argument("--pretrain-epochs", type=int, default=50)
    parser.add_argument("--rollout-episodes", type=int, default=2)
    parser.add_argument("--rollout-steps", type=int, default=1_000,
                        help="steps per rollout at most (the episode length caps it)")
    parser.add_argument("--hidden", type=int, nargs="+", default=None,
                        help="hidden sizes of the reward model and SAC (default: the presets')")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "archive" / "figures")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    command = "python experiments/figures.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    tasks = PAPER_TASKS.items() if args.paper_tasks else [(args.env, args.feedback)]
    return [draw(args, env_id, feedback, command) for env_id, feedback in tasks]


def draw(args: argparse.Namespace, env_id: str, feedback: str, command: str) -> dict:
    """Draws the three figures of one task and returns what ``figures.json`` holds.

    Args:
        args: the options :func:`main` parsed (steps, scale, sizes, output folder).
        env_id: the task.
        feedback: the feedback whose presets the run takes.
        command: the command line, recorded in ``figures.json``.
    """
    out = args.out / slug(env_id)
    out.mkdir(parents=True, exist_ok=True)
    fb = feedback_preset(env_id, feedback, sdp=True, scale=args.scale)
    fb = fb.override(
        schedule={"random_steps": args.random_steps, "unsup_steps": args.unsup_steps,
                  "agent_update_steps": args.agent_update_steps
                  or fb.schedule.agent_update_steps or fb.schedule.feedback_frequency},
        sdp={"pretrain_max_epochs": args.pretrain_epochs})
    sac = sac_preset(env_id, feedback, args.scale)
    if args.hidden:
        fb = fb.override(reward_model={"hidden_sizes": tuple(args.hidden)})
        sac = sac.override(hidden_sizes=tuple(args.hidden))
    # The run ends with SDP's agent update phase.
    fb = fb.override(schedule={"learning_steps": fb.schedule.agent_update_steps})
    total = fb.run_length()
    logger = RunLogger(out / "run", {}, wandb_mode="disabled")
    # The evaluation schedule is pushed past the run: these figures need no curve.
    trainer = HumanInTheLoopTrainer.build(env_id, sac, fb, out / "run", logger, seed=args.seed,
                                          eval_every=total + 1, progress=False)

    # -- random steps (and exploration): the sub-optimal data, with their true rewards
    trainer.collect_random()
    trainer.standardize_reward_inputs()
    stored = trainer.buffer.rows()
    random_rewards = stored.get(("next", "reward"))[stored.get(PRIOR_KEY).reshape(-1)]
    trainer.explore_unsupervised()
    reward_fig = plot_true_reward_distribution(
        random_rewards, trainer.r_min, out / "true_reward_random.png",
        title=f"{env_id}: true reward of {len(random_rewards)} random-policy transitions")

    # -- SDP: pre-training, then the agent update phase, with rollouts on either side
    before = rollout_states(trainer, args.rollout_episodes, args.rollout_steps)
    trainer.pretrain_reward()
    weight_fig = plot_weight_histograms(trainer.reward_model, out / "reward_weights.png",
                                        title=f"{env_id}: reward model after pre-training")
    trainer.agent_update()  # relabels the prior rows with the pre-trained r̂ ≈ r_min first
    after = rollout_states(trainer, args.rollout_episodes, args.rollout_steps)
    state_fig = plot_state_distributions(
        before, after, out / "state_distributions.png",
        labels=("after reward pre-training", "after agent update phase"),
        title=f"{env_id}: states of policy rollouts")
    logger.close()

    summary = {
        "command": command, "env_id": env_id, "r_min": trainer.r_min,
        "true_reward_mean": float(reward_fig.values["mean"]),
        "true_reward_mean_abs_gap": float(reward_fig.values["mean_abs_gap"]),
        "weight_fraction_zero": {k.split("/")[0]: float(v) for k, v in weight_fig.values.items()
                                 if k.endswith("/fraction_zero")},
        "state_features_drawn": state_fig.values["features"].tolist(),
        "state_mean_shift": (after.mean(0) - before.mean(0)).abs().max().item(),
        # Relative to the checkout when inside it: the file is committed under results/.
        "figures": [_shown(f.path) for f in (reward_fig, weight_fig, state_fig)],
    }
    (out / "figures.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
