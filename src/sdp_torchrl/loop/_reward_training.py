"""Fitting the reward ensemble to the labels gathered so far, and how well it tracks the true
reward."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.objectives import LossModule

from sdp_torchrl.data import PRIOR_KEY


def fit_reward_model(
    loss_fn: LossModule,
    optimizer: torch.optim.Optimizer,
    dataset: TensorDictBase,
    *,
    max_epochs: int,
    batch_size: int = 128,
    stop_accuracy: float | None = 0.97,
    generator: torch.Generator | None = None,
    device: str | torch.device | None = None,
) -> dict[str, float]:
    """Trains on every label so far, for up to ``max_epochs`` passes.

    As in BPref: each epoch is a pass over the labelled set in a fresh random order;
    training stops early once the epoch's accuracy exceeds ``stop_accuracy`` (preference
    losses only; a rating loss has no accuracy and runs all epochs). A loss built with
    ``member_batches=True`` gets one random order per ensemble member, as BPref draws them,
    so each member trains on its own batches (still one vectorised call); otherwise every
    member sees the same batches.

    Args:
        loss_fn: :class:`~sdp_torchrl.rewards.BradleyTerryLoss` or
            :class:`~sdp_torchrl.rewards.RatingMSELoss` (or one that extends them).
        optimizer: Adam over the reward model's parameters, kept across sessions.
        dataset: the labelled queries, batch ``[N]``.
        max_epochs: upper bound on passes.
        batch_size: queries per step (per member, with ``member_batches``).
        stop_accuracy: early-stop threshold; None disables it.
        generator: for the shuffling, a CPU generator: the order is drawn on the CPU and
            indexes the labelled set wherever it lives.
        device: the reward model's device; the labelled set (the feedback store keeps it
            on the CPU) is moved there once, before the first epoch. None: left where it is.

    Returns:
        ``reward_model/loss``, ``reward_model/accuracy`` (NaN for ratings) and
        ``reward_model/epochs``.
    """
    n = dataset.batch_size[0]
    if n == 0:
        return {"reward_model/loss": float("nan"), "reward_model/accuracy": float("nan"),
                "reward_model/epochs": 0}
    if device is not None:
        dataset = dataset.to(device)
    steps = math.ceil(n / batch_size)
    members = loss_fn.reward_model.num_members if getattr(loss_fn, "member_batches", False) else 0
    loss_value, accuracy, epoch = float("nan"), float("nan"), 0
    for epoch in range(1, max_epochs + 1):  # noqa: B007 (the last epoch is reported)
        if members:  # [M, n]: row m is member m's order, all drawn at once
            order = torch.rand(members, n, generator=generator).argsort(-1)
        else:
            order = torch.randperm(n, generator=generator)
        if device is not None:
            order = order.to(device)  # one copy per epoch, not one per leaf and batch
        # Summed on the loss's device (float64, as Python floats would be): one host sync
        # per epoch, for the early stop, not one per step.
        total, correct, counted = 0.0, 0.0, 0
        for step in range(steps):
            idx = order[..., step * batch_size:(step + 1) * batch_size]
            count = idx.shape[-1]
            out = loss_fn(dataset[idx])
            loss = sum(v for k, v in out.items() if k.startswith("loss_"))
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total = total + loss.detach().double() * count
            if "accuracy" in out.keys():  # NaN when a batch has nothing to score
                batch_accuracy = out["accuracy"].detach().double()
                scored = ~batch_accuracy.isnan()
                correct = correct + torch.where(scored, batch_accuracy, 0.0) * count
                counted = counted + scored * count
        loss_value = float(total) / n
        counted, correct = int(counted), float(correct)
        accuracy = correct / counted if counted else float("nan")
        if stop_accuracy is not None and counted and accuracy > stop_accuracy:
            break
    return {"reward_model/loss": loss_value, "reward_model/accuracy": accuracy,
            "reward_model/epochs": epoch}


@torch.no_grad()
def true_reward_correlation(rows: TensorDictBase, prior_key: str = PRIOR_KEY) -> float:
    """Pearson correlation between learned and true reward over the online rows of an agent
    buffer (``AgentReplayBuffer.rows()``): a diagnostic no reference logs. NaN with fewer
    than two online rows or a constant column.

    Args:
        rows: stored rows with ``prior_key``, ``("next", "learned_reward")`` and
            ``("next", "reward")``.
        prior_key: the marker column of prior rows (left out).
    """
    online = ~rows.get(prior_key).reshape(-1)
    if online.sum() < 2:
        return float("nan")
    learned = rows.get(("next", "learned_reward"))[online].reshape(-1)
    true = rows.get(("next", "reward"))[online].reshape(-1)
    if learned.std() == 0 or true.std() == 0:
        return float("nan")
    return float(torch.corrcoef(torch.stack([learned, true]))[0, 1])
