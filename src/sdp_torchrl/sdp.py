"""The two phases of SDP (the paper's Algorithm 1).

1. **Reward model pre-training**: regress r̂ on the sub-optimal transitions, all
   pseudo-labelled ``r_min`` (:func:`pretrain_reward_model`).
2. **Agent update**: start the agent's buffer with the same data, relabel it with the
   pre-trained model, and let the agent interact and update briefly, so that the first
   queries cover new behaviour (:func:`start_agent_update`, then
   :func:`agent_update_phase`). Its transitions go to the
   agent buffer and to the reward model's query pool at every step; the prior data never
   enters the query pool.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any, Literal

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase

from sdp_torchrl.agents import SACAgent
from sdp_torchrl.data import TRAJ_KEY, AgentReplayBuffer, SuboptimalDataset
from sdp_torchrl.rewards import PretrainMSELoss, RewardEnsemble, relabel_buffer_
from sdp_torchrl.training import collect_and_update, make_collector, progress_bar, stopwatch

log = logging.getLogger("sdp_torchrl.sdp")

PretrainForm = Literal["per_transition", "segment_sum"]


def _segment_starts(traj_ids: torch.Tensor, length: int) -> torch.Tensor:
    """Start indices ``i`` such that rows ``i .. i+length-1`` lie in one trajectory."""
    n = traj_ids.shape[0]
    if n < length:
        return torch.empty(0, dtype=torch.long)
    starts = torch.arange(n - length + 1)
    return starts[traj_ids[starts] == traj_ids[starts + length - 1]]


@torch.no_grad()
def _predictions(model: RewardEnsemble, obs: torch.Tensor, act: torch.Tensor,
                 chunk: int = 65_536) -> torch.Tensor:
    """Per-member predictions ``[N, M]`` for every row, in large chunks."""
    return torch.cat([model.member_rewards(obs[i:i + chunk], act[i:i + chunk])
                      for i in range(0, obs.shape[0], chunk)])


def _full_data_mse(pred: torch.Tensor, r_min: float, starts: torch.Tensor | None,
                   length: int) -> float:
    """The convergence measure: the loss's own form on every row (or segment) at once.

    Per transition: mean of (r̂ - r_min)². Segment sum: mean of ((Σ r̂ - T r_min) / T)², over
    every valid segment start, from one cumulative sum (per-step scale, so one threshold
    serves both forms).
    """
    if starts is None:
        return float((pred - r_min).pow(2).mean())
    csum = torch.cat([torch.zeros(1, pred.shape[1], dtype=torch.float64, device=pred.device),
                      pred.double().cumsum(0)])
    sums = csum[starts + length] - csum[starts]
    return float(((sums - length * r_min) / length).pow(2).mean())


def pretrain_reward_model(
    reward_model: RewardEnsemble,
    dataset: SuboptimalDataset | TensorDictBase,
    r_min: float,
    *,
    form: PretrainForm = "per_transition",
    activation: str | None = "tanh",
    lr: float = 3e-4,
    batch_size: int = 128,
    max_epochs: int = 50,
    target_mse: float = 1e-3,
    segment_length: int = 50,
    seed: int = 0,
    progress: bool = True,
    optimizer: torch.optim.Optimizer | None = None,
) -> dict[str, Any]:
    """SDP phase 1: regression of r̂ on the pseudo-labelled sub-optimal data.

    Adam with lr 3e-4 and batch 128 (``tab:reward_model_hyperparameters``). One epoch is
    one pass over the data in a fresh random order.

    **Convergence rule**: after each epoch the loss's own error is measured for every member
    on the *whole* dataset (per transition: mean of (r̂ - r_min)²; segment sum: mean of
    ((Σ r̂ - T·r_min) / T)² over every segment); training stops at the first epoch where it
    is below ``target_mse`` (default 1e-3, a root-mean-square error of about 0.03 per
    step), or after ``max_epochs``. An epoch draws as many samples (transitions, or
    segments) as the data has transitions. The authors' code instead stops its segment-sum loss below
    0.03 and retrains on the growing buffer every 128 steps (its cost grows quadratically
    with the data); training once on the collected data is the paper's Algorithm 1.

    Runs on the reward model's device: the inputs are copied there once; the shuffling is
    drawn on the CPU (``seed``) and indexes them there.

    Args:
        reward_model: the ensemble to pre-train (in place).
        dataset: sub-optimal transitions (``observation``, ``action``; with
            ``("collector", "traj_ids")`` for the segment form).
        r_min: the pseudo-label, the task's minimum per-step reward (0 in the paper).
        form: ``"per_transition"`` (default; the paper's Section 4 read as single
            transitions) or ``"segment_sum"`` (segments of ``segment_length`` regressed on
            ``segment_length * r_min``, as the authors' code does); see
            :class:`~sdp_torchrl.rewards.PretrainMSELoss`.
        activation: the output activation for pre-training (the table prescribes tanh);
            the swap is logged. None keeps the model's current one.
        lr: Adam learning rate.
        batch_size: transitions (or segments) per step.
        max_epochs: upper bound on passes over the data.
        target_mse: the stopping threshold of the convergence rule.
        segment_length: segment length of the ``segment_sum`` form.
        seed: seeds the shuffling.
        progress: show a progress bar.
        optimizer: an optimiser over the model's parameters to step (one kept from here
            through the feedback sessions, ``reward_model.one_optimizer``); None: a fresh
            Adam with ``lr``.

    Returns:
        Metrics: ``reward_model/pretrain_loss`` (last epoch's training loss),
        ``reward_model/pretrain_mse`` (full-data MSE), ``reward_model/pretrain_pred_mean``,
        ``reward_model/pretrain_epochs``, ``reward_model/pretrain_converged`` and
        ``time/pretrain``.

    Raises:
        ValueError: if ``r_min`` lies outside the range of the pre-training activation.
    """
    with stopwatch() as elapsed:
        if activation is not None and activation != reward_model.output_activation:
            reward_model.set_output_activation(activation, reason="SDP pre-training")
        reward_model.check_r_min(r_min)
        data = dataset.data if isinstance(dataset, SuboptimalDataset) else dataset
        obs_key, act_key = reward_model.in_keys
        # Pre-training reads only (s, a): the labels are the constant r_min, never the stored
        # true reward. Load the two inputs once (out of a memmap, if that is where they live),
        # onto the model's device.
        device = next(reward_model.parameters()).device
        obs = data.get(obs_key).to(device=device, dtype=torch.float32, copy=True)
        act = data.get(act_key).to(device=device, dtype=torch.float32, copy=True)
        for name, value in (("observation", obs), ("action", act)):
            if not torch.isfinite(value).all():
                raise ValueError(f"The sub-optimal data's {name} holds NaN or inf; "
                                 "clean the dataset before pre-training.")
        loss_fn = PretrainMSELoss(reward_model, r_min, form=form)
        optim = optimizer if optimizer is not None else torch.optim.Adam(reward_model.parameters(),
                                                                          lr=lr)
        gen = torch.Generator().manual_seed(seed)

        if form == "segment_sum":
            traj = data.get(TRAJ_KEY) if TRAJ_KEY in data.keys(True) else torch.zeros(len(obs), dtype=torch.long)
            # Segment starts are indices: computed on the CPU, like the shuffling.
            starts = _segment_starts(traj.reshape(-1).cpu(), segment_length)
            if len(starts) == 0:
                raise ValueError(f"No trajectory of the data is {segment_length} steps long; "
                                 "lower segment_length or use form='per_transition'.")
            offsets = torch.arange(segment_length)
        else:
            starts = None
        # One epoch draws as many samples (transitions or segments) as there are transitions.
        per_epoch = len(obs)

        metrics: dict[str, Any] = {}
        steps_per_epoch = math.ceil(per_epoch / batch_size)
        bar = progress_bar(total=max_epochs, desc="SDP pre-training", unit="epoch", disable=not progress)
        converged, epoch, loss_value = False, 0, float("nan")
        for epoch in range(1, max_epochs + 1):  # noqa: B007 (the last epoch is reported)
            if form == "segment_sum":
                chosen = starts[torch.randint(len(starts), (per_epoch,), generator=gen)]
                order = chosen[:, None] + offsets  # [S, T] row indices
            else:
                order = torch.randperm(len(obs), generator=gen)
            order = order.to(device)
            running = torch.zeros((), dtype=torch.float64, device=device)
            for step in range(steps_per_epoch):
                idx = order[step * batch_size:(step + 1) * batch_size]
                td = TensorDict({obs_key: obs[idx], act_key: act[idx]}, batch_size=idx.shape)
                loss = loss_fn(td)["loss_reward"]
                optim.zero_grad(set_to_none=True)
                loss.backward()
                optim.step()
                running += loss.detach().double()  # summed on the device: no sync per step
            loss_value = float(running) / steps_per_epoch
            pred = _predictions(reward_model, obs, act)
            pred_mean = float(pred.mean())
            mse = _full_data_mse(pred, r_min, starts, segment_length)
            bar.update(1)
            bar.set_postfix(mse=f"{mse:.2e}", mean=f"{pred_mean:.3f}")
            if mse < target_mse:
                converged = True
                break
        bar.close()
        metrics.update({
            "reward_model/pretrain_loss": loss_value,
            "reward_model/pretrain_mse": mse,
            "reward_model/pretrain_pred_mean": pred_mean,
            "reward_model/pretrain_epochs": epoch,
            "reward_model/pretrain_converged": float(converged),
            "time/pretrain": elapsed(),
        })
        log.info("SDP pre-training: %d epochs, MSE %.2e, mean prediction %.4f (r_min %g)%s",
                 epoch, mse, pred_mean, r_min, "" if converged else " (not converged)")
        return metrics


def start_feedback_phase(reward_model: RewardEnsemble, activation: str) -> None:
    """Switches the output activation for the feedback phase, keeping the weights.

    The paper's table prescribes tanh for pre-training and, for most tasks, leaky ReLU
    afterwards. The reference code made this swap silently through a config default; here
    it is a call, logged by :meth:`RewardEnsemble.set_output_activation`.
    """
    if activation != reward_model.output_activation:
        reward_model.set_output_activation(activation, reason="feedback phase")


def _check_learned_reward(agent: SACAgent) -> None:
    if agent.reward_key != "learned_reward":
        raise ValueError(
            f"The agent's critic reads {agent.reward_key!r}; a feedback run must train on the "
            "learned reward: build SACAgent(..., reward_key='learned_reward').")


def start_agent_update(
    agent: SACAgent,
    buffer: AgentReplayBuffer,
    reward_model: RewardEnsemble,
    *,
    reset_updates: int = 100,
    freeze_prior: bool = False,
    prior_value: float | None = None,
    chunk_size: int = 4_096,
    update_fn: Callable[[TensorDictBase], TensorDictBase] | None = None,
) -> TensorDictBase | None:
    """SDP phase 2's start, as in Algorithm 1 and the authors' code: relabel every stored
    transition (the prior data included) with the pre-trained model, so that their learned
    reward becomes r̂(s, a), close to ``r_min``; then reset the critics and take
    ``reset_updates`` gradient steps on the relabelled buffer.

    Args:
        agent: the SAC agent; its critic must read ``learned_reward``.
        buffer: the agent buffer, already prefilled with the pseudo-labelled prior data.
        reward_model: the pre-trained ensemble.
        reset_updates: gradient steps right after the reset.
        freeze_prior: keep the prior rows at their pseudo-label when relabelling (ablation).
        prior_value: with ``freeze_prior``, the value written to the prior rows (their
            ``r_min`` pseudo-label); None keeps what they hold, which for rows collected
            through the env's LearnedReward transform is the untrained model's output.
        chunk_size: rows per model call when relabelling.
        update_fn: one gradient step on a sampled batch, returning the loss TensorDict;
            default ``agent.update``.

    Returns:
        The last reset update's losses, or None after no update.
    """
    _check_learned_reward(agent)
    update = agent.update if update_fn is None else update_fn
    relabel_buffer_(buffer, reward_model, chunk_size=chunk_size, freeze_prior=freeze_prior,
                    prior_value=prior_value)
    agent.reset_critic()
    out = None
    for _ in range(reset_updates):
        out = update(buffer.sample())
    return out


def agent_update_phase(
    agent: SACAgent,
    env: EnvBase,
    buffer: AgentReplayBuffer,
    *,
    num_steps: int,
    store: Callable[[TensorDictBase], None],
    frames_per_batch: int = 1,
    progress: bool = True,
    postproc=None,
    on_batch=None,
    update_fn: Callable[[TensorDictBase], TensorDictBase] | None = None,
    name: str = "agent_update",
    desc: str = "SDP agent update",
) -> dict[str, Any]:
    r"""SDP phase 2: the agent learns briefly on the prefilled buffer before any feedback.

    Call :func:`start_agent_update` first (relabel, critic reset). For ``num_steps`` env
    steps (by default the feedback frequency, as the paper's training details say), the
    phase acts, ``store``\ s each batch (the agent buffer and the query pool, as the fairness
    table says), and takes ``updates_per_step`` SAC updates per env step after each batch
    of ``frames_per_batch`` steps.

    Args:
        agent: the SAC agent; its critic must read ``learned_reward``.
        env: the training env, with a :class:`~sdp_torchrl.rewards.LearnedReward` transform
            so online transitions carry r̂ like the prior data (one built with
            ``per_step=False`` writes zeros: pass a ``postproc`` that applies it to each
            batch, as the trainer does).
        buffer: the agent buffer the updates sample from.
        num_steps: env steps of the phase.
        store: writes each collected batch (the trainer's fairness-table store: the
            agent buffer and the query pool).
        frames_per_batch: env steps per collector batch; updates follow each batch. The
            collector runs the actor on the agent's ``device`` (the CPU for an agent without
            one) and stores its batches there (:func:`~sdp_torchrl.training.make_collector`);
            the env steps on the CPU.
        progress: show a progress bar.
        postproc: applied to each collected batch before it is stored (the Collector's
            ``postproc``), e.g. to make trajectory ids unique across phases.
        on_batch: called with each batch after the updates (evaluation, logging).
        update_fn: one gradient step on a sampled batch, returning the loss TensorDict;
            default ``agent.update`` (RUNE passes one that adds its exploration bonus).
        name: the phase's name in the metrics (the trainer's baseline warm-up runs this
            phase as ``"warmup"``).
        desc: the progress bar's label.

    Returns:
        Metrics: the last SAC update's losses under ``train/``,
        ``train/<name>_steps`` and ``time/<name>``.
    """
    _check_learned_reward(agent)
    update = agent.update if update_fn is None else update_fn
    with stopwatch() as elapsed:
        collector = make_collector(env, agent.actor, frames_per_batch=frames_per_batch,
                                   total_frames=num_steps, device=getattr(agent, "device", None),
                                   postproc=postproc)
        done = 0

        def after_batch(batch):
            nonlocal done
            done += batch.numel()
            if on_batch is not None:
                on_batch(batch)

        last = collect_and_update(
            collector, store=store, update=lambda: update(buffer.sample()),
            updates_per_step=agent.cfg.updates_per_step, after_batch=after_batch,
            bar=progress_bar(total=num_steps, desc=desc, unit="step",
                          disable=not progress))
        metrics: dict[str, Any] = {}
        if last is not None:
            metrics.update({f"train/{k}": float(v) for k, v in last.items()})
        metrics[f"train/{name}_steps"] = done
        metrics[f"time/{name}"] = elapsed()
        return metrics
