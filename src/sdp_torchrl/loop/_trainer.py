"""The human-in-the-loop trainer: PEBBLE's loop, with SDP's phases and clean seams.

Phase order (every env step of every phase counts on the training-step axis, for every
method, so curves line up):

1. ``schedule.random_steps`` uniform random actions. In SDP runs they *are* the sub-optimal
   data (pseudo-labelled ``r_min``); baselines get the same transitions as seed steps, in
   the agent buffer and in the query pool (the paper's fairness rule).
2. ``schedule.unsup_steps`` of PEBBLE's state-entropy exploration (SAC on a k-NN intrinsic
   reward). In SDP runs with ``sdp.unsup_as_suboptimal`` they join the sub-optimal data and
   stay out of the query pool.
3. SDP only: reward pre-training on the sub-optimal data, then the agent update phase
   (``schedule.agent_update_steps``, default the feedback frequency) whose transitions
   enter the query pool. The ablation switches of :class:`~sdp_torchrl.loop.SDPConfig`
   (``pretrain``, ``agent_update``, ``pretrain_init``, ``suboptimal_source``,
   ``relabel_prior``) act here and in every relabel.
4. Feedback sessions every ``schedule.feedback_frequency`` steps until the budget is spent: select
   queries, ask the teacher, persist, train the reward model, relabel the whole buffer.
   Baselines have their first session right after exploration (with
   ``queries.baseline_pool="online"``, after one episode of the untrained actor: their
   pool holds no earlier step; with ``schedule.warmup_steps``, after a warm-up in the place
   of SDP's agent update phase, on the untrained reward model, whose steps fill the pool in
   place of that first episode), then PEBBLE's critic reset and reset updates; SDP's agent
   update phase already reset the critic.

The trainer runs phases on parts built beforehand (:func:`~sdp_torchrl.loop.build_parts`:
the policy learner and the reward loss are parts, so Deep TAMER hands in its greedy actor and
SURF its semi-supervised loss). Seams for the methods built on this loop (each a subclass
that overrides only these, all called from :meth:`HumanInTheLoopTrainer.train`, never from
the constructor):

- ``agent_step``: one gradient step on a sampled batch (RUNE adds its bonus here);
- ``after_env_steps``: called after each collected batch's updates (MRN's meta step);
- ``after_answers``: called after each session's answers are stored, before training
  (SURF draws its unlabeled pairs here);
- ``extra_state`` / ``load_extra_state``: a method's own state in the checkpoint;
- the ``Teacher`` protocol (human teachers, Deep TAMER's Q-value teacher).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs.utils import RandomPolicy

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.algos import StateEntropyBonus, StoredNeighbours
from sdp_torchrl.data import (
    PRIOR_KEY,
    TRAJ_KEY,
    SuboptimalDataset,
    as_env_batch,
    fake_transitions,
)
from sdp_torchrl.feedback import Teacher
from sdp_torchrl.loop._checkpoint import read_checkpoint, write_checkpoint
from sdp_torchrl.loop._config import FeedbackConfig
from sdp_torchrl.loop._fairness import Destination, destination
from sdp_torchrl.loop._parts import TrainerParts, build_parts, check_teacher
from sdp_torchrl.loop._reward_training import fit_reward_model, true_reward_correlation
from sdp_torchrl.rewards import relabel_buffer_
from sdp_torchrl.sdp import (
    agent_update_phase,
    pretrain_reward_model,
    start_agent_update,
    start_feedback_phase,
)
from sdp_torchrl.training import (
    RunLogger,
    collect_and_update,
    evaluate,
    make_collector,
    progress_bar,
    rng_state,
    set_rng_state,
    stopwatch,
)


class HumanInTheLoopTrainer:
    """PEBBLE / R-PEBBLE, with or without SDP, on one env and one teacher.

    The constructor only stores its parts: it builds nothing, touches no disk and calls no
    seam. :func:`~sdp_torchrl.loop.build_parts` builds them from the configs, and
    :meth:`build` does both.

    Args:
        parts: the envs, networks, buffers, store and teacher
            (:func:`~sdp_torchrl.loop.build_parts`; its ``seed`` seeds the trainer's
            generators).
        sac_cfg: SAC hyperparameters (its ``frames_per_batch`` is the collection block of
            every phase that runs the policy).
        fb_cfg: the reward-model schedule; the run is ``fb_cfg.run_length()`` env steps
            long (random + exploration + ``schedule.learning_steps``).
        run_dir: where checkpoints go.
        logger: the run's logger.
        eval_every: env steps between evaluations (paper: 10 000).
        eval_episodes: episodes per evaluation (paper: 10).
        checkpoint_every: env steps between checkpoints in the feedback phase (one is also
            written after every feedback session).
        progress: show progress bars.

    Raises:
        ValueError, TypeError: the teacher answers another kind of query, or lacks the
            Teacher protocol's ``state_dict`` / ``load_state_dict``.
    """

    def __init__(
        self,
        parts: TrainerParts,
        sac_cfg: SACConfig,
        fb_cfg: FeedbackConfig,
        run_dir: str | Path,
        logger: RunLogger,
        *,
        eval_every: int = 10_000,
        eval_episodes: int = 10,
        checkpoint_every: int = 10_000,
        progress: bool = True,
    ) -> None:
        check_teacher(parts.teacher, parts.kind)
        self.parts = parts
        self.cfg, self.sac_cfg = fb_cfg, sac_cfg
        self.run_dir = Path(run_dir)
        self.logger = logger
        self.device, self.seed = parts.device, parts.seed
        self.total_steps = fb_cfg.run_length()
        self.env, self.eval_env, self.labeller = parts.env, parts.eval_env, parts.labeller
        self.task = self.env.task
        self.prior_data = parts.prior_data
        self.reward_model, self.agent = parts.reward_model, parts.agent
        self.buffer, self.pool, self.store = parts.buffer, parts.pool, parts.store
        self.kind, self.teacher = parts.kind, parts.teacher
        self.reward_loss, self.reward_optim = parts.reward_loss, parts.reward_optim
        self.eval_every, self.eval_episodes = eval_every, eval_episodes
        self.checkpoint_every = checkpoint_every
        self.progress = progress
        self.bonus = StateEntropyBonus()
        self.generator = torch.Generator().manual_seed(self.seed)
        self.step = 0
        self.sessions = 0
        #: Where the run stands: ``"start"`` (nothing saved yet), ``"first_session"`` (the
        #: first feedback session is due: PEBBLE's start) or ``"feedback"`` (the feedback
        #: phase). Saved in every checkpoint, so a resume knows which step comes next.
        self.phase = "start"
        self._traj_offset = 0
        self._last_feedback_step = 0
        self._last_save_step = 0
        self.last_eval: dict[str, float] = {}
        #: Wall seconds by phase (:func:`~sdp_torchrl.training.stopwatch`), logged as
        #: ``time/<name>`` at the end; ``benchmarks/throughput.py`` reads them per phase.
        self.timings: dict[str, float] = {}

    @classmethod
    def build(
        cls,
        env_id: str,
        sac_cfg: SACConfig,
        fb_cfg: FeedbackConfig,
        run_dir: str | Path,
        logger: RunLogger,
        *,
        seed: int = 0,
        teacher: Teacher | None = None,
        prior_data: SuboptimalDataset | None = None,
        device: str | torch.device | None = None,
        eval_every: int = 10_000,
        eval_episodes: int = 10,
        checkpoint_every: int = 10_000,
        progress: bool = True,
        parts: dict[str, Any] | None = None,
        **options: Any,
    ) -> HumanInTheLoopTrainer:
        """:func:`~sdp_torchrl.loop.build_parts`, then the trainer on those parts.

        Args:
            env_id, sac_cfg, fb_cfg, run_dir, seed, teacher, prior_data, device: as
                :func:`~sdp_torchrl.loop.build_parts`.
            logger, eval_every, eval_episodes, checkpoint_every, progress: as the class.
            parts: further :func:`~sdp_torchrl.loop.build_parts` arguments (``agent=``,
                ``store=``, ``make_reward_loss=``...).
            **options: the subclass's own constructor arguments (a method's
                ``method_cfg``).

        Examples:
            >>> import tempfile
            >>> from sdp_torchrl.agents import SACConfig
            >>> from sdp_torchrl.loop import FeedbackConfig, HumanInTheLoopTrainer
            >>> from sdp_torchrl.training import RunLogger
            >>> run_dir = tempfile.mkdtemp()
            >>> fb = FeedbackConfig().override(
            ...     schedule={"random_steps": 500, "unsup_steps": 0, "learning_steps": 500})
            >>> trainer = HumanInTheLoopTrainer.build(
            ...     "dmc:pendulum-swingup", SACConfig(hidden_sizes=(8,)), fb, run_dir,
            ...     RunLogger(run_dir, {}, wandb_mode="disabled"))
            >>> trainer.total_steps
            1000
        """
        built = build_parts(env_id, sac_cfg, fb_cfg, run_dir, seed=seed, teacher=teacher,
                            prior_data=prior_data, device=device,
                            **(parts or {}))
        return cls(built, sac_cfg, fb_cfg, run_dir, logger, eval_every=eval_every,
                   eval_episodes=eval_episodes, checkpoint_every=checkpoint_every,
                   progress=progress, **options)

    # ----------------------------------------------------------------- seams
    def agent_step(self, sample: TensorDictBase) -> TensorDictBase:
        """One agent gradient step on a batch sampled from the agent buffer."""
        return self.agent.update(sample)

    def after_env_steps(self, batch: TensorDictBase) -> None:
        """Called after each collected batch and its agent updates, once the step counter
        has moved (SDP's agent update phase and the feedback phase)."""

    def after_answers(self, queries: TensorDictBase, answers: TensorDictBase) -> None:
        """Called after a session's answers are stored, before the reward model trains."""

    def extra_state(self) -> dict[str, Any]:
        """A method's own state, saved with every checkpoint (tensors and plain values)."""
        return {}

    def load_extra_state(self, state: dict[str, Any]) -> None:
        """Restores what :meth:`extra_state` saved."""

    # --------------------------------------------------------------- helpers
    @property
    def r_min(self) -> float:
        return self.task.r_min

    def _postproc(self, batch: TensorDictBase) -> TensorDictBase:
        """Every collected batch: its learned rewards, in one ensemble call, and run-unique
        trajectory ids."""
        return self._unique_traj_ids(self.labeller(batch))

    def _unique_traj_ids(self, batch: TensorDictBase) -> TensorDictBase:
        """Each phase has its own collector, whose trajectory ids restart at 0; shift them
        so ids stay unique over the run (segments never join two trajectories)."""
        if TRAJ_KEY in batch.keys(True):
            batch.set(TRAJ_KEY, batch.get(TRAJ_KEY) + self._traj_offset)
        return batch

    def _end_phase(self) -> None:
        if len(self.buffer):
            ids = self.buffer.rows().get(TRAJ_KEY)
            self._traj_offset = int(ids.abs().max()) + 2

    def _on_env_batch(self, batch: TensorDictBase) -> None:
        self._advance(batch)
        self.after_env_steps(batch)

    def _count(self, batch: TensorDictBase) -> None:
        """Counts env steps (the random phase: no evaluation in it, see backfill_evaluations)."""
        self.step += batch.numel()

    def _bar(self, steps: int, desc: str):
        return progress_bar(total=steps, desc=desc, unit="step", disable=not self.progress)

    def _advance(self, batch: TensorDictBase) -> None:
        """Counts env steps and runs the evaluation schedule."""
        prev, self.step = self.step, self.step + batch.numel()
        if self.step // self.eval_every > prev // self.eval_every:
            self.evaluate()

    def evaluate(self) -> dict[str, float]:
        with stopwatch(self.timings, "eval"):
            self.last_eval, _ = evaluate(self.eval_env, self.agent.actor, self.eval_episodes)
        self.logger.log({**self.last_eval, "feedback/labels": self.store.num_labels()}, self.step)
        return self.last_eval

    def _collector(self, policy, steps: int, random: bool = False) -> Collector:
        # Random steps need no update between env steps: collect them in large batches.
        # Policy phases collect the SAC config's block, then update. Either is sized to
        # divide the count exactly (a Collector rounds up to whole batches).
        batch = math.gcd(steps, 1000) if random else self._block(steps)
        return make_collector(self.env, policy, frames_per_batch=batch, total_frames=steps,
                              device=self.device, postproc=self._postproc)

    def _block(self, steps: int) -> int:
        """Env steps per collected batch of a policy phase: the SAC config's
        ``frames_per_batch``, cut so that it divides the phase's steps and the feedback
        frequency (a session is due at a batch boundary, so it is never late)."""
        wanted = self.sac_cfg.frames_per_batch
        block = math.gcd(math.gcd(steps, wanted), self.cfg.schedule.feedback_frequency)
        if block < wanted and block < 100:
            # Same updates per env step, but collected nearly step by step: slower, and
            # not the block schedule the preset names.
            warnings.warn(f"{steps} env steps with feedback every "
                          f"{self.cfg.schedule.feedback_frequency} "
                          f"cut the {wanted}-step collection block to {block}; use step counts "
                          f"that are multiples of {wanted} to keep it.", stacklevel=2)
        return block

    def _destination(self, phase: str) -> Destination:
        """Where ``phase``'s transitions go in this run (the fairness table)."""
        sdp = self.cfg.sdp
        return destination(phase, sdp=sdp.enabled, agent_update_phase=sdp.agent_update,
                           exploration_as_suboptimal=sdp.unsup_as_suboptimal,
                           baseline_pool=self.cfg.queries.baseline_pool)

    def _relabel(self) -> None:
        """Relabels the agent buffer with the current reward model; with
        ``sdp.relabel_prior=False`` the prior rows are written ``r_min`` instead (the
        no-relabel ablation and the Yu et al. (2022) baseline)."""
        with stopwatch(self.timings, "relabel"):
            relabel_buffer_(self.buffer, self.reward_model,
                            freeze_prior=not self.cfg.sdp.relabel_prior, prior_value=self.r_min)

    def _store(self, batch: TensorDictBase, phase: str) -> None:
        """Stores a phase's batch where the fairness table sends it."""
        where = self._destination(phase)
        batch = batch.reshape(-1).exclude("loc", "scale")
        batch.set(PRIOR_KEY, torch.full((*batch.batch_size, 1), where.prior, dtype=torch.bool,
                                        device=batch.device))
        self.buffer.extend(batch)
        if where.query_pool:
            self.pool.extend(batch)

    # ----------------------------------------------------------------- phases
    def collect_random(self) -> None:
        """Phase 1: uniform random actions (the sub-optimal data / the seed steps).

        With ``prior_data`` its transitions take this phase's place instead, one for one on
        the step axis (chosen: SDP's later phases then start at the same step as with
        target-task random data, so the two curves of the paper's transfer figure align).
        They are marked prior in SDP and baseline runs alike (the baselines get them as seed
        steps, the fairness rule) and never enter the query pool: their true reward is the
        source task's, so a scripted teacher would rate them for the wrong task.
        """
        with stopwatch(self.timings, "random"):
            if self.prior_data is not None:
                batch = as_env_batch(self.prior_data, self.env, self.r_min)[: self.total_steps]
                self._store(self._unique_traj_ids(batch), "prior_data")
                self.step += batch.numel()
            else:
                steps = min(self.cfg.schedule.random_steps, self.total_steps)
                collector = self._collector(RandomPolicy(self.env.action_spec), steps,
                                            random=True)
                # SDP: D_sub; the baseline: the same transitions as seed steps (FAIRNESS).
                collect_and_update(collector, store=lambda batch: self._store(batch, "random"),
                                   after_batch=self._count, bar=self._bar(steps, "random steps"))
            self._end_phase()

    def standardize_reward_inputs(self) -> None:
        """With ``reward_model.input_standardization="random_steps"``, r̂ standardises its
        inputs by the random steps' mean and std (called right after them: the buffer holds
        only their rows)."""
        if self.cfg.reward_model.input_standardization == "random_steps":
            rows = self.buffer.rows()
            self.reward_model.set_input_standardization(rows["observation"], rows["action"])

    def backfill_evaluations(self, since: int = 0) -> None:
        """Logs the evaluations due between env step ``since`` and now, after the random
        steps: the actor did not change during them, so one evaluation stands for every
        evaluation step they crossed."""
        crossed = self.step // self.eval_every - since // self.eval_every
        if crossed:
            metrics, _ = evaluate(self.eval_env, self.agent.actor, self.eval_episodes)
            self.last_eval = metrics
            for k in range(since // self.eval_every + 1, self.step // self.eval_every + 1):
                self.logger.log({**metrics, "feedback/labels": 0}, k * self.eval_every)

    def explore_unsupervised(self) -> None:
        """Phase 2: PEBBLE's state-entropy exploration."""
        steps = min(self.cfg.schedule.unsup_steps, self.total_steps - self.step)
        if steps <= 0:
            return
        # Evaluations inside the phase count here and under "eval" alike.
        with stopwatch(self.timings, "unsup"):
            self.agent.set_reward_key("intrinsic_reward")
            # BPref's state entropy: the k-NN distance of the sampled s_t to all stored states
            # (s_t is stored itself, hence the (k+1)-th neighbour). Stored rows never change
            # until the buffer wraps, so each row's neighbours are kept as rows arrive and an
            # update looks its batch up; a buffer that would wrap is searched per update.
            lookup = len(self.buffer) + steps <= self.buffer.storage.max_size
            neighbours = StoredNeighbours(k=self.bonus.k) if lookup else None
            stored = {}

            def store(batch):
                self._store(batch, "exploration")
                rows = self.buffer.rows()
                if lookup:
                    neighbours.extend(rows[len(neighbours):].get("observation"))
                else:
                    stored["observation"] = rows.get("observation")

            def update():
                sample = self.buffer.sample()
                if lookup:
                    bonus = self.bonus.normalise(neighbours.kth(sample.get("index")))
                else:
                    bonus = self.bonus(sample.get("observation"), stored["observation"])
                sample.set(("next", "intrinsic_reward"), bonus)
                return self.agent.update(sample)

            collect_and_update(self._collector(self.agent.actor, steps), store=store, update=update,
                               updates_per_step=self.sac_cfg.updates_per_step,
                               after_batch=self._advance,
                               bar=self._bar(steps, "unsupervised exploration"))
            self.agent.set_reward_key("learned_reward")
            self._end_phase()

    def collect_first_episode(self) -> None:
        """A baseline whose query pool holds only learning-phase transitions
        (``queries.baseline_pool="online"``) has nothing to ask about after its seed steps:
        it collects one episode with the untrained actor and no updates (the reference
        loop's first block), then holds its first session on it."""
        steps = min(self.task.episode_length, self.total_steps - self.step)
        if steps <= 0:
            return
        with stopwatch(self.timings, "first_episode"):
            collect_and_update(self._collector(self.agent.actor, steps),
                               store=lambda batch: self._store(batch, "feedback"),
                               after_batch=self._advance, bar=self._bar(steps, "first episode"))
            self._end_phase()

    def pretraining_inputs(self) -> TensorDictBase:
        """The inputs of SDP's pre-training: the prior rows of the agent buffer, or with
        ``sdp.suboptimal_source="fake"`` as many N(0, 1) observations and actions
        (``sec:fake_input_study``; the paper drew 50 000, its number of random steps)."""
        stored = self.buffer.rows()
        prior = stored.get(PRIOR_KEY).reshape(-1)
        if self.cfg.sdp.suboptimal_source == "random":
            return stored[prior].select("observation", "action", TRAJ_KEY)
        n = int(prior.sum())
        fake = fake_transitions(self.env, n, seed=self.seed).data
        # The fake rows are i.i.d., so any run of them is as good a segment as another: one
        # trajectory id lets the segment-sum form draw segments (each row alone is too short).
        fake.set(TRAJ_KEY, torch.zeros(n, dtype=torch.long))
        return fake.select("observation", "action", TRAJ_KEY)

    def pretrain_reward(self) -> dict[str, Any]:
        """SDP phase 1: r̂ regressed on ``r_min`` over the sub-optimal data (or zero-init,
        the ablation), then the feedback phase's output activation."""
        sdp = self.cfg.sdp
        metrics: dict[str, Any] = {}
        if sdp.pretrain and sdp.pretrain_init == "zero":
            if self.r_min != 0.0:
                raise ValueError(f"A zero-weight model outputs 0, not this task's r_min "
                                 f"{self.r_min}; sdp.pretrain_init='zero' needs r_min = 0.")
            self.reward_model.zero_init_()
            metrics["reward_model/pretrain_zero_init"] = 1.0
        elif sdp.pretrain:
            with stopwatch(self.timings, "pretrain"):
                metrics.update(pretrain_reward_model(
                    self.reward_model, self.pretraining_inputs(), self.r_min,
                    form=sdp.pretrain_form, activation=sdp.pretrain_activation,
                    max_epochs=sdp.pretrain_max_epochs, target_mse=sdp.pretrain_target_mse,
                    optimizer=self.reward_optim if self.cfg.reward_model.one_optimizer else None,
                    segment_length=self.cfg.queries.segment_length, seed=self.seed,
                    progress=self.progress))
        start_feedback_phase(self.reward_model, self.cfg.reward_model.feedback_activation)
        if metrics:
            self.logger.log(metrics, self.step)
        return metrics

    def agent_update(self) -> dict[str, Any]:
        """SDP phase 2: the agent learns on the prefilled buffer, relabelled by the
        pre-trained r̂, for ``schedule.agent_update_steps`` (default: one feedback period)."""
        sdp, schedule = self.cfg.sdp, self.cfg.schedule
        if not sdp.agent_update:
            return {}
        steps = schedule.agent_update_steps or schedule.feedback_frequency
        # Without pre-training the model has learned nothing about the prior rows: they
        # keep their r_min pseudo-label (Algorithm 1's D_agent <- D_sub).
        return self._learn_before_feedback(
            "agent_update", steps, freeze_prior=not (sdp.relabel_prior and sdp.pretrain),
            desc="SDP agent update")

    def warmup(self) -> dict[str, Any]:
        """A baseline's warm-up (``schedule.warmup_steps``): SDP's agent update phase on
        the untrained reward model, its transitions in the query pool, without the
        pre-training and the ``r_min`` labels before it."""
        return self._learn_before_feedback(
            "warmup", self.cfg.schedule.warmup_steps,
            freeze_prior=not self.cfg.sdp.relabel_prior, desc="warm-up")

    def _learn_before_feedback(self, phase: str, steps: int, *, freeze_prior: bool,
                               desc: str) -> dict[str, Any]:
        """SDP's agent update phase, or a baseline's warm-up (``phase``): relabel the buffer
        and reset the critic (:func:`~sdp_torchrl.sdp.start_agent_update`), then ``steps``
        env steps of SAC on r̂, stored as ``phase``."""
        steps = min(steps, self.total_steps - self.step)
        if steps <= 0:
            return {}
        with stopwatch(self.timings, phase) as elapsed:
            start_agent_update(self.agent, self.buffer, self.reward_model,
                               reset_updates=self.cfg.schedule.reset_updates,
                               freeze_prior=freeze_prior, prior_value=self.r_min,
                               update_fn=self.agent_step)
            metrics = agent_update_phase(
                self.agent, self.env, self.buffer, num_steps=steps,
                store=lambda batch: self._store(batch, phase),
                progress=self.progress, postproc=self._postproc,
                frames_per_batch=self._block(steps),
                on_batch=self._on_env_batch, update_fn=self.agent_step, name=phase,
                desc=desc)
            metrics[f"time/{phase}"] = elapsed()  # the relabel and the reset included
            self._end_phase()
        self.logger.log(metrics, self.step)
        return metrics

    def feedback_session(self) -> dict[str, float]:
        """Phase 4, one session: select, persist, ask, train, relabel."""
        queries_cfg = self.cfg.queries
        remaining = queries_cfg.budget - self.store.num_labels()
        n = min(queries_cfg.per_session, remaining)
        if n <= 0:
            self._last_feedback_step = self.step  # budget spent: check again a period later
            return {}
        with stopwatch(self.timings, "feedback_sessions") as elapsed:
            returns = self.pool.episode_returns(last=10)
            if returns:
                self.teacher.observe_returns(float(np.mean(returns)), self.task.episode_length)
            queries = self.kind.draw_queries(
                self.pool, self.reward_model, n, candidates=n * queries_cfg.candidate_multiplier,
                sampling=queries_cfg.sampling, generator=self.generator)
            ids = self.store.add_queries(queries, env_step=self.step, session=self.sessions + 1,
                                         kind=self.kind.name)
            # The ids let a human teacher journal each answer under its store id (crash-safe).
            queries = queries.clone(recurse=False).set("query_id",
                                                       torch.tensor(ids, dtype=torch.int64))
            return self._hold_session(queries, env_step=self.step, elapsed=elapsed)

    def _hold_session(self, queries: TensorDictBase, *, env_step: int,
                      elapsed: Callable[[], float]) -> dict[str, float]:
        """The rest of a session whose queries are in the store: ask the teacher about
        ``queries`` (those still unanswered), train, relabel, log. Counts the session.

        Args:
            queries: the session's unanswered queries, with their store ``query_id``.
            env_step: the step at which the session's queries were stored (the next
                session is due a feedback period after it).
            elapsed: the seconds since the session started (its :func:`~sdp_torchrl.training.stopwatch`).
        """
        self.sessions += 1
        skipped = 0
        if len(queries):
            answers = self._ask(queries)
            skipped = int((~answers.get("mask")).sum())
        metrics = self.fit_reward()
        self._relabel()
        metrics.update({
            "feedback/labels": self.store.num_labels(),
            "feedback/sessions": self.sessions,
            "feedback/skipped": skipped,
            "reward_model/true_corr": true_reward_correlation(self.buffer.rows()),
            "time/feedback_session": elapsed(),
        })
        self._last_feedback_step = env_step
        self.logger.log(metrics, self.step)
        return metrics

    def _ask(self, queries: TensorDictBase) -> TensorDictBase:
        """Asks the teacher about stored queries (each with its ``query_id``; a ``session``
        field gives their session's number), records the answers, then
        :meth:`after_answers`. Returns the answers."""
        queries = queries.clone(recurse=False).set(
            "session", torch.full((len(queries),), self.sessions, dtype=torch.int64))
        with stopwatch() as asked:
            answers = self.teacher.answer(queries)
        self.store.record_batch(queries.get("query_id").tolist(), answers,
                                teacher=self.teacher.name, time_taken_s=asked())
        self.after_answers(queries, answers)
        return answers

    def fit_reward(self) -> dict[str, float]:
        """Fits the reward model on every stored label (``cfg.reward_model``'s schedule)."""
        rm = self.cfg.reward_model
        with stopwatch(self.timings, "reward_training"):
            return fit_reward_model(
                self.reward_loss, self.reward_optim, self.store.training_set(self.kind.name),
                max_epochs=rm.max_epochs, batch_size=rm.batch_size,
                stop_accuracy=self.kind.stop_accuracy(rm.stop_accuracy),
                generator=self.generator, device=self.device)

    # ------------------------------------------------------------ checkpoints
    @property
    def checkpoint_dir(self) -> Path:
        return self.run_dir / "checkpoint"

    def save(self) -> None:
        """Checkpoints everything the run needs to resume: networks, optimisers, the agent
        buffer, the query pool, counters, the phase and RNG states. (The labels themselves
        are already on disk in the feedback store.)"""
        with stopwatch(self.timings, "checkpoint"):
            self._write_checkpoint()
        self._last_save_step = self.step

    def _write_checkpoint(self) -> None:
        write_checkpoint(self.checkpoint_dir, {
            "agent": self.agent.state_dict(),
            "reward_model": self.reward_model.state_dict(),
            "reward_activation": self.reward_model.output_activation,
            "reward_optim": self.reward_optim.state_dict(),
            "step": self.step, "sessions": self.sessions, "phase": self.phase,
            "last_feedback_step": self._last_feedback_step, "traj_offset": self._traj_offset,
            "num_prior": self.buffer.num_prior, "labels": self.store.num_labels(),
            "teacher": self.teacher.state_dict(), "generator": self.generator.get_state(),
            "bonus": vars(self.bonus.stats), "rng": rng_state(), "last_eval": self.last_eval,
            "timings": self.timings, "extra": self.extra_state(),
            "queries": self.store.num_queries,
        }, self.buffer, self.pool)

    def resume(self) -> bool:
        """Restores the last checkpoint, if any; returns whether it did.

        Labels given after the checkpoint are still in the store. Queries stored after it
        are those of the session the run stopped in: that session is held now (its
        unanswered queries asked, the reward model refit on every stored label) and
        counted, and the next one is due a feedback period after its queries were stored.
        :attr:`phase` says what :meth:`train` runs next.
        """
        state = read_checkpoint(self.checkpoint_dir, self.buffer, self.pool)
        if state is None:
            return False
        self.agent.load_state_dict(state["agent"])
        if self.reward_model.output_activation != state["reward_activation"]:
            self.reward_model.set_output_activation(state["reward_activation"], reason="resume")
        self.reward_model.load_state_dict(state["reward_model"])
        self.reward_optim.load_state_dict(state["reward_optim"])
        self.buffer.num_prior = state["num_prior"]
        self.teacher.load_state_dict(state["teacher"])
        self.generator.set_state(state["generator"])
        vars(self.bonus.stats).update(state["bonus"])
        set_rng_state(state["rng"])
        self.step, self.sessions = state["step"], state["sessions"]
        # Checkpoints written before the phase was saved had a first-session flag.
        self.phase = state.get("phase", "first_session" if state.get("first_session_due")
                               else "feedback")
        self._last_feedback_step = state["last_feedback_step"]
        self._traj_offset = state["traj_offset"]
        self.last_eval, self.timings = state["last_eval"], state["timings"]
        self.load_extra_state(state.get("extra", {}))
        if self.store.num_queries > state["queries"]:
            # One batch of queries per session: the last batch is the interrupted session's.
            with stopwatch(self.timings, "feedback_sessions") as elapsed:
                self._hold_session(self.store.pending_queries(self.kind.name),
                                   env_step=self.store.sessions()[-1]["env_step"],
                                   elapsed=elapsed)
        elif self.store.num_labels() != state["labels"]:
            self.fit_reward()
            self._relabel()
        self._end_phase()  # the next collector's trajectory ids start past the stored ones
        self._last_save_step = self.step
        print(f"[loop] resumed at env step {self.step} with {self.store.num_labels()} labels")
        return True

    def train(self) -> dict[str, Any]:
        """Runs every phase to ``total_steps``; returns a summary.

        A run with a checkpoint in ``run_dir`` resumes where it was saved: right before the
        first feedback session (a crash, or a stop to label offline, while a person answers
        it), or in its feedback phase. One that stopped before its first checkpoint (before
        the first feedback session) restarts.
        """
        try:
            return self._run_phases()
        finally:
            # Every answer is already fsync'ed; this frees the answers file's handle (the
            # store reopens it if the trainer records again).
            self.store.close()

    def _run_phases(self) -> dict[str, Any]:
        """The body of :meth:`train`: resume or start, then the feedback phase."""
        with stopwatch() as elapsed:
            if not self.resume():
                self.start()
            if self.phase == "first_session":
                with stopwatch(self.timings, "first_session"):
                    self.first_feedback_session()
            self.feedback_phase()  # SAC on r̂, a feedback session every feedback_frequency
            if self.step % self.eval_every:
                self.evaluate()
            self.logger.log({f"time/{k}": v for k, v in self.timings.items()}, self.step)
            return {"steps": self.step, "final_score": self.last_eval.get("eval/score"),
                    "labels": self.store.num_labels(), "sessions": self.sessions,
                    "wall_time_s": elapsed()}

    def start(self) -> None:
        """Algorithm 1's steps before the first feedback session, in order, then a
        checkpoint that says the first session is due."""
        if self.store.num_queries:
            raise RuntimeError(
                f"{self.store.path} holds feedback but {self.checkpoint_dir} holds no "
                "checkpoint to resume from; move the store (and the run's human/ folder, "
                "if any) away to start afresh.")
        self.collect_random()  # the sub-optimal data (SDP), the seed steps (baseline)
        self.standardize_reward_inputs()  # r̂'s inputs by the random steps, if set
        self.backfill_evaluations()  # the evaluations due during the random steps
        self.explore_unsupervised()  # PEBBLE's state-entropy exploration
        if self.cfg.sdp.enabled:
            self.pretrain_reward()  # SDP phase 1: r̂ -> r_min on the sub-optimal data
            self.agent_update()  # SDP phase 2: the agent learns on them
        elif self.cfg.schedule.warmup_steps:
            self.warmup()  # a baseline learns before its first session, as SDP's phase 2
        elif self.cfg.queries.baseline_pool == "online":
            self.collect_first_episode()  # the pool's first episode, for the first session
        # A person may take long over the first session, or stop to label offline: with a
        # checkpoint here a restart asks only the queries still unanswered.
        self.phase = "first_session"
        self.save()

    def first_feedback_session(self) -> None:
        """PEBBLE's start: the first feedback session (unless a resume held it), PEBBLE's
        critic reset, then a checkpoint of the feedback phase."""
        if self.sessions == 0:
            self.feedback_session()
        sdp_reset_it = self.cfg.sdp.enabled and self.cfg.sdp.agent_update
        if self.cfg.schedule.critic_reset and not sdp_reset_it:
            # PEBBLE: first session at the end of exploration or of the warm-up (or of SDP's
            # pre-training, when its agent update phase is ablated), then critic reset.
            # (SDP's agent update phase reset the critic already.)
            self.agent.reset_critic()
            for _ in range(self.cfg.schedule.reset_updates):
                self.agent_step(self.buffer.sample())
        self.phase = "feedback"
        self.save()

    def feedback_phase(self) -> None:
        """Phase 4: SAC on the learned reward, with feedback sessions on schedule."""
        remaining = self.total_steps - self.step
        if remaining > 0:
            bar = self._bar(remaining, "feedback phase")

            def after_batch(batch):
                self._on_env_batch(batch)
                if self.step - self._last_feedback_step >= self.cfg.schedule.feedback_frequency:
                    if self.feedback_session():
                        self.save()
                if self.step - self._last_save_step >= self.checkpoint_every:
                    self.save()
                if self.last_eval and bar is not None:
                    bar.set_postfix(score=f"{self.last_eval['eval/score']:.1f}",
                                    sessions=self.sessions, refresh=False)

            # Its sessions, evaluations and checkpoints count here and under their own names.
            with stopwatch(self.timings, "feedback_phase"):
                collect_and_update(self._collector(self.agent.actor, remaining),
                                   store=lambda batch: self._store(batch, "feedback"),
                                   update=lambda: self.agent_step(self.buffer.sample()),
                                   updates_per_step=self.sac_cfg.updates_per_step,
                                   after_batch=after_batch, bar=bar)

