"""Would keeping SDP's r_min labels in the reward's training stop its speed extrapolation?

    python experiments/diagnostics/anchor_refit.py RUN [RUN ...] --weights 0 1 5 20
    python experiments/diagnostics/anchor_refit.py RUN --weights 0 --standardize
    python experiments/diagnostics/anchor_refit.py RUN --weights 0 --input-bounds

A diagnostic of issue "The paper's effect, shown" (``results/archive/effect_bisection.md``). SDP
regresses the reward onto ``r_min`` over the sub-optimal rows once, before the first label;
from then on only the Bradley-Terry loss trains it, and nothing keeps the prior rows at
``r_min``. This replays a finished SDP run's reward training offline, from its own
checkpointed prior rows (``is_prior`` in ``checkpoint/buffer``: the random steps, and the
exploration steps when the run counted them as sub-optimal) and its own labels, session by
session, with an extra term in every Bradley-Terry step:

    loss = BT(labels batch) + weight * mean over members of r̂(s, a)² on 128 prior rows (r_min = 0)

``weight`` 0 is the run's own training (a check of the replay against the run's final model,
whose grid is printed first). ``--standardize`` replays each weight a second time with the
model's inputs standardised by the prior rows' mean and std
(``fb.reward_model.input_standardization``; a run standardises by its random steps alone,
which are its prior rows unless it counted the exploration as sub-optimal). ``--input-bounds``
replays weight 0 two more ways, each bounding what the reward reads beyond the prior rows'
range: the standardised inputs clamped to ``±CLIP`` stds, and inputs standardised by every
row of the final buffer (prior and online) instead of the prior rows. For each weight it prints the reward's mean over the prior
rows and the final reward on the angle x |ω| grid of ``reward_coverage.py``. No agent is
trained: the labels are the run's, so what an anchored reward would have shown the teacher
is not asked.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import torch
import yaml
from probe_cartpole_reward import load_reward_model
from queried_segments import labels_by_session
from reward_coverage import ANGLES, NEEDS, SPEEDS, _reward, _rows
from tensordict import TensorDictBase

from sdp_torchrl.loop import fit_reward_model
from sdp_torchrl.rewards import BradleyTerryLoss, RewardEnsemble
from sdp_torchrl.sdp import pretrain_reward_model, start_feedback_phase

ROOT = Path(__file__).resolve().parents[2]
ANCHOR_BATCH = 128
CLIP = 3.0  # stds: the random steps' abs ω p99 (4.6 rad/s) is about 3 of their stds


class ClampedInputs(RewardEnsemble):
    """A reward ensemble whose standardised inputs are clamped to ``±clip`` (the
    ``--input-bounds`` replay; not a library option: ``results/archive/effect_bisection.md``, step 23)."""

    clip = CLIP

    def _input(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return super()._input(observation, action).clamp(-self.clip, self.clip)


class AnchoredLoss:
    """Bradley-Terry on a batch of labels plus ``weight`` × the MSE of r̂ to ``r_min`` on
    ``ANCHOR_BATCH`` prior rows drawn afresh each step (the ``loss_anchor`` entry, which
    :func:`fit_reward_model` adds to the BT loss)."""

    def __init__(self, bt: BradleyTerryLoss, prior: TensorDictBase, r_min: float, weight: float,
                 generator: torch.Generator) -> None:
        self.bt, self.prior, self.r_min, self.weight, self.generator = bt, prior, r_min, weight, generator
        self.reward_model = bt.reward_model
        self.member_batches = bt.member_batches

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        out = self.bt(batch)
        if self.weight:
            rows = self.prior[torch.randint(len(self.prior), (ANCHOR_BATCH,), generator=self.generator)]
            pred = self.reward_model.member_rewards(rows["observation"], rows["action"])
            out.set("loss_anchor", self.weight * (pred - self.r_min).pow(2).mean())
        return out


def replay(run_dir: Path, weight: float, standardize: bool = False, *,
           clamp: bool = False, stats_of_every_row: bool = False) -> RewardEnsemble:
    """The run's reward training, replayed with the anchor at ``weight`` (and inputs
    standardised by the prior rows with ``standardize``): its final model.

    ``clamp`` clamps the standardised inputs to ``±CLIP`` (:class:`ClampedInputs`);
    ``stats_of_every_row`` standardises by every row of the final buffer instead of the
    prior rows. Either needs ``standardize``."""
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    fb = cfg["resolved_feedback"]
    rm, sdp = fb["reward_model"], fb["sdp"]
    rows = _rows(run_dir)
    prior = rows[rows["is_prior"].reshape(-1)].select("observation", "action")
    seed = int(cfg["seed"])
    torch.manual_seed(seed)
    if (clamp or stats_of_every_row) and not standardize:
        raise ValueError("clamp and stats_of_every_row bound standardised inputs: pass standardize.")
    model = (ClampedInputs if clamp else RewardEnsemble)(
        prior["observation"].shape[-1], prior["action"].shape[-1],
        num_members=rm["num_members"], hidden_sizes=tuple(rm["hidden_sizes"]))
    if standardize:
        stats = rows if stats_of_every_row else prior
        model.set_input_standardization(stats["observation"], stats["action"])
    pretrain_reward_model(model, prior, 0.0, form=sdp["pretrain_form"],
                          activation=sdp["pretrain_activation"],
                          max_epochs=sdp["pretrain_max_epochs"],
                          segment_length=fb["queries"]["segment_length"], seed=seed, progress=False)
    start_feedback_phase(model, rm["feedback_activation"])
    generator = torch.Generator().manual_seed(seed)
    loss = AnchoredLoss(BradleyTerryLoss(model, member_batches=True), prior, 0.0, weight, generator)
    optim = torch.optim.Adam(model.parameters(), lr=rm["lr"])
    labels, sessions = labels_by_session(run_dir)
    for k in sorted(set(sessions.tolist())):
        fit_reward_model(loss, optim, labels[sessions <= k], max_epochs=rm["max_epochs"],
                         batch_size=rm["batch_size"], stop_accuracy=rm["stop_accuracy"],
                         generator=generator)
    return model


def grid(model: RewardEnsemble, title: str, prior: TensorDictBase) -> list[str]:
    """The angle x |ω| grid (cart at 0, still, action 0) and the prior rows' mean r̂."""
    mean_prior = float(_reward(model, prior["observation"], prior["action"]).mean())
    lines = [f"| {title} | {mean_prior:+.3f} |"]
    for cos, sin in ANGLES.values():
        states = torch.tensor([[0.0, cos, sin, 0.0, w] for w in SPEEDS])
        lines[-1] += " " + " ".join(f"{v:+.2f}" for v in _reward(model, states, torch.zeros(len(SPEEDS), 1)).tolist()) + " |"
    return lines


def report(run_dir: Path, weights: list[float], standardize: bool = False,
           input_bounds: bool = False) -> list[str]:
    if missing := [name for name in NEEDS if not (run_dir / name).exists()]:
        sys.exit(f"{run_dir} is not a finished cartpole preference run with a checkpoint: "
                 f"{', '.join(missing)} missing.")
    if not yaml.safe_load((run_dir / "config.yaml").read_text()).get("sdp"):
        sys.exit(f"{run_dir} is not an SDP run: it has no r_min-labelled prior rows to anchor.")
    rows = _rows(run_dir)
    prior = rows[rows["is_prior"].reshape(-1)]
    speed = prior["observation"][:, 4].abs()
    lines = [f"### `{run_dir}`", "",
             f"{len(prior)} prior rows at r_min (abs ω p99 {float(torch.quantile(speed, 0.99)):.1f}, "
             f"max {float(speed.max()):.1f}); r̂ is the ensemble mean, cart at 0, still, action 0.", "",
             "| model | mean r̂ of the prior rows | " + " | ".join(
                 f"{name}: abs ω = " + " / ".join(f"{w:g}" for w in SPEEDS) for name in ANGLES) + " |",
             "|---|---|" + "---|" * len(ANGLES)]
    lines += grid(load_reward_model(run_dir), "the run's final model", prior)
    for std in (False, True) if standardize else (False,):
        for weight in weights:
            title = f"replayed, {'inputs standardised, ' if std else ''}anchor weight {weight:g}"
            lines += grid(replay(run_dir, weight, std), title, prior)
            print(lines[-1], flush=True)
    if input_bounds:
        for title, how in ((f"replayed, standardised inputs clamped to ±{CLIP:g}, anchor weight 0",
                            {"clamp": True}),
                           ("replayed, standardised by every row of the final buffer, anchor weight 0",
                            {"stats_of_every_row": True})):
            lines += grid(replay(run_dir, 0.0, True, **how), title, prior)
            print(lines[-1], flush=True)
    return lines + [""]


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", nargs="+", type=Path, help="finished SDP cartpole preference runs")
    parser.add_argument("--weights", nargs="+", type=float, default=[0.0, 1.0, 5.0, 20.0])
    parser.add_argument("--standardize", action="store_true",
                        help="also replay with inputs standardised by the prior rows")
    parser.add_argument("--input-bounds", action="store_true",
                        help=f"also replay weight 0 with standardised inputs clamped to ±{CLIP:g} "
                             "and standardised by every row of the final buffer")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "archive" / "effect_bisection" / "anchor_refit.md")
    args = parser.parse_args(argv)
    if any(w < 0 for w in args.weights):
        parser.error("--weights must be >= 0")
    torch.set_num_threads(1)
    command = "python experiments/diagnostics/anchor_refit.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    lines = ["# A persistent r_min anchor in the reward's training, replayed offline", "",
             f"Command: `{command}` ({time.strftime('%Y-%m-%d %H:%M')}).", ""]
    for run_dir in args.run_dirs:
        lines += report(run_dir, args.weights, args.standardize, args.input_bounds)
    text = "\n".join(lines)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    return text


if __name__ == "__main__":
    main()
