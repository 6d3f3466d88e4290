"""The trainer's external prior-data seam (the transfer experiment's D_sub), and where it
puts its learners (the device)."""

from __future__ import annotations

import pytest
import torch

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.data import PRIOR_KEY, DatasetMismatchError, collect_suboptimal, make_agent_buffer
from sdp_torchrl.data._suboptimal import TRAJ_KEY
from sdp_torchrl.loop import (
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
)
from sdp_torchrl.training import RunLogger
from sdp_torchrl.utils import resolve_device

from ..conftest import requires_cuda

SAC = SACConfig(hidden_sizes=(16, 16), batch_size=16)


def _trainer(tmp_path, env_id, prior_data, sdp=True):
    fb = FeedbackConfig(sdp=SDPConfig(enabled=sdp),
                        reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                        queries=QueryConfig(budget=4),
                        schedule=ScheduleConfig(random_steps=500, unsup_steps=0, learning_steps=500))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    return HumanInTheLoopTrainer.build(env_id, SAC, fb, tmp_path, logger,
                                       eval_every=10_000, progress=False, prior_data=prior_data)


@pytest.fixture(scope="module")
def stand_data():
    return collect_suboptimal("dmc:walker-stand", 300, seed=1, progress=False)


@pytest.mark.parametrize("sdp", [True, False])
def test_prior_data_replaces_the_random_steps(tmp_path, stand_data, sdp):
    trainer = _trainer(tmp_path, "dmc:walker-walk", stand_data, sdp=sdp)
    trainer.collect_random()
    # 300 prior transitions, not the config's 500 random steps.
    assert trainer.step == 300 and len(trainer.buffer) == 300
    stored = trainer.buffer.storage._storage[:300]
    assert stored.get(PRIOR_KEY).all()
    assert torch.equal(stored.get("observation"), stand_data.data.get("observation"))
    assert torch.equal(stored.get("action"), stand_data.data.get("action"))
    assert (stored.get(("next", "learned_reward")) == trainer.r_min).all()
    assert torch.equal(stored.get(TRAJ_KEY), stand_data.data.get(TRAJ_KEY))
    # Their true reward is walker-stand's: a scripted teacher must never see them.
    assert len(trainer.pool) == 0
    # Online batches still fit the same storage afterwards, with fresh trajectory ids.
    trainer.cfg = trainer.cfg.override(schedule={"unsup_steps": 50})
    trainer.explore_unsupervised()
    online = trainer.buffer.storage._storage[300:350]
    assert len(trainer.buffer) == 350
    # Exploration joins D_sub only in SDP runs (unsup_as_suboptimal).
    assert (online.get(PRIOR_KEY) == sdp).all() and len(trainer.pool) == (0 if sdp else 50)
    assert online.get(TRAJ_KEY).min() > stand_data.data.get(TRAJ_KEY).max()


def test_every_collected_row_carries_the_models_label_of_its_state_and_action(tmp_path):
    # The trainer labels each collected batch in one call (LearnedReward(per_step=False)
    # and its postproc): no row may keep the env's zero placeholder.
    trainer = _trainer(tmp_path, "dmc:cartpole-swingup", None, sdp=False)
    torch.manual_seed(3)
    for p in trainer.reward_model.parameters():  # labels far from 0, unlike a fresh model's
        torch.nn.init.normal_(p)
    trainer.collect_random()
    trainer.cfg = trainer.cfg.override(schedule={"unsup_steps": 100})
    trainer.explore_unsupervised()
    rows = trainer.buffer.rows()
    assert len(rows) == 600
    with torch.no_grad():
        members = torch.stack([trainer.reward_model.member_rewards(o[None], a[None])[0]
                               for o, a in zip(rows["observation"], rows["action"], strict=True)])
    want = members.mean(-1, keepdim=True)
    assert (rows["next", "learned_reward"] != 0).all()
    torch.testing.assert_close(rows["next", "learned_reward"], want, atol=1e-5, rtol=1e-5)


def test_sdp_pretrains_on_the_prior_data(tmp_path, stand_data):
    trainer = _trainer(tmp_path, "dmc:walker-walk", stand_data)
    trainer.collect_random()
    trainer.cfg = trainer.cfg.override(sdp={"pretrain_max_epochs": 1},
                                       schedule={"agent_update_steps": 20, "reset_updates": 1})
    trainer.pretrain_reward()
    trainer.agent_update()
    assert trainer.step == 320


def test_another_robots_data_is_rejected_before_training(tmp_path):
    cheetah = collect_suboptimal("dmc:cheetah-run", 50, progress=False)
    with pytest.raises(DatasetMismatchError, match=r"robot cheetah.*robot walker.*same robot"):
        _trainer(tmp_path, "dmc:walker-walk", cheetah)


# ----------------------------------------------------------------------- device placement
def _learner_tensors(trainer) -> dict[str, torch.Tensor]:
    """The agent's and the reward model's parameters and buffers, and the optimiser states."""
    agent = trainer.agent
    out = {f"agent.{k}": v for k, v in [*agent.loss.named_parameters(),
                                        *agent.loss.named_buffers()]}
    out.update({f"reward.{k}": v for k, v in trainer.reward_model.named_parameters()})
    for name, optim in (("critic", agent.critic_optim), ("actor", agent.actor_optim),
                        ("alpha", agent.alpha_optim), ("reward", trainer.reward_optim)):
        for i, state in enumerate(optim.state.values()):
            out.update({f"{name}_optim.{i}.{k}": v for k, v in state.items() if torch.is_tensor(v)})
    return out


def _off_device(trainer, device) -> dict[str, str]:
    stored = trainer.buffer.storage._storage
    tensors = {**_learner_tensors(trainer),
               **{f"buffer.{k}": v for k, v in stored.items(True, True)}}
    return {k: str(v.device) for k, v in tensors.items() if v.device != device}


def _tiny(tmp_path, device, method="pebble"):
    from sdp_torchrl.methods import make_trainer, method_config, method_feedback_config

    fb = FeedbackConfig(
        sdp=SDPConfig(enabled=True, pretrain_max_epochs=1),
        reward_model=RewardModelConfig(max_epochs=2, hidden_sizes=(16,), num_members=2),
        queries=QueryConfig(budget=4, per_session=2, segment_length=10, pool_episodes=1),
        schedule=ScheduleConfig(random_steps=100, unsup_steps=50, learning_steps=150,
                                agent_update_steps=50, feedback_frequency=50, reset_updates=2))
    extra = {"mrn": {"meta_steps": 50}, "surf": {"crop_min": 8, "crop_max": 10}}.get(method, {})
    method_cfg = method_config(method, "dmc:pendulum-swingup", "cpu", extra)
    fb = method_feedback_config(method, fb, method_cfg).override(queries={"segment_length": 10})
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    return make_trainer(method, "dmc:pendulum-swingup", SAC, fb, tmp_path, logger,
                        method_cfg=method_cfg, eval_every=10_000,
                        eval_episodes=1, progress=False, device=device)


def test_the_trainer_builds_every_learner_on_its_device(tmp_path, device):
    trainer = _tiny(tmp_path, device)
    assert trainer.reward_loss.member_batches  # each member on its own batches, as PEBBLE
    assert trainer.device == device and trainer.agent.device == device
    assert trainer.reward_model.device == device and trainer.buffer.device == device
    trainer.collect_random()  # CPU env steps, stored on the device
    assert len(trainer.buffer) == 100
    assert not _off_device(trainer, device)
    # The query pool stays on the CPU: teachers and the feedback store read it.
    assert trainer.pool._buffer.storage.device == torch.device("cpu")


def test_an_explicit_cuda_device_without_a_gpu_fails_before_any_env_is_built(tmp_path,
                                                                              monkeypatch):
    import sdp_torchrl.loop._parts as parts_module

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(parts_module, "make_env", lambda *a, **k: pytest.fail("env built"))
    with pytest.raises(ValueError, match=r"device=cpu.*device=auto"):
        _tiny(tmp_path, "cuda")


def _run_on(tmp_path, device, method, resume_on=None):
    """A whole tiny run on ``device``; with ``resume_on``, phases 1-3 and the first session
    on ``device``, then the rest resumed from that checkpoint on ``resume_on``."""
    trainer = _tiny(tmp_path, device, method)
    if resume_on is None:
        return trainer, trainer.train()
    trainer.start()
    trainer.first_feedback_session()  # ends with a checkpoint
    assert not _off_device(trainer, resolve_device(device))
    resumed = _tiny(tmp_path, resume_on, method)
    summary = resumed.train()
    assert resumed.step == summary["steps"] and resumed.sessions > trainer.sessions
    return resumed, summary


@requires_cuda
@pytest.mark.parametrize("method", ["pebble", "rune", "surf", "mrn"])
def test_a_tiny_run_trains_on_cuda_and_resumes_on_the_cpu(tmp_path, method):
    cuda = resolve_device("cuda")
    trainer, summary = _run_on(tmp_path / "gpu", "cuda", method)
    assert summary["steps"] == 300 and summary["labels"] == 4
    assert not _off_device(trainer, cuda)
    if method == "surf":
        assert trainer.unlabeled["segment_0", "observation"].device == cuda
    # A GPU checkpoint resumes on a CPU (and a CPU one on a GPU).
    for first, then in (("cuda", "cpu"), ("cpu", "cuda")):
        trainer, summary = _run_on(tmp_path / f"{first}_{then}", first, method, resume_on=then)
        assert summary["steps"] == 300 and summary["labels"] == 4
        assert not _off_device(trainer, resolve_device(then))


class _AnswerOnlyTeacher:
    """Answers preferences, but cannot be checkpointed."""

    name, kind = "answer-only", "preference"

    def answer(self, queries):
        raise AssertionError("never asked")

    def observe_returns(self, mean_return, episode_length):
        pass


def test_a_teacher_without_state_dict_is_refused_before_training(tmp_path):
    fb = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                        queries=QueryConfig(budget=4),
                        schedule=ScheduleConfig(random_steps=100, unsup_steps=0, learning_steps=200))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    with pytest.raises(TypeError, match=r"lacks \['state_dict', 'load_state_dict'\]"):
        HumanInTheLoopTrainer.build("dmc:pendulum-swingup", SAC, fb, tmp_path, logger,
                                    progress=False, teacher=_AnswerOnlyTeacher())


def test_collaborators_handed_in_are_the_ones_trained(tmp_path):
    from sdp_torchrl.data import make_agent_buffer
    from sdp_torchrl.feedback import FeedbackStore, QueryPool
    from sdp_torchrl.rewards import RewardEnsemble

    fb = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1,
                                                       max_epochs=1),
                        queries=QueryConfig(budget=4, per_session=2, segment_length=10,
                                            pool_episodes=1),
                        schedule=ScheduleConfig(random_steps=200, unsup_steps=0, learning_steps=200,
                                                feedback_frequency=100, reset_updates=1))
    model = RewardEnsemble(3, 1, num_members=2, hidden_sizes=(8,), output_activation="leaky_relu")
    buffer = make_agent_buffer(400, SAC.batch_size)
    pool = QueryPool(1000, segment_length=10, seed=0)
    store = FeedbackStore(tmp_path / "my_store")
    before = [p.clone() for p in model.parameters()]
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", SAC, fb, tmp_path, logger,
                                          eval_every=10_000, eval_episodes=1, progress=False,
                                          parts={"reward_model": model, "buffer": buffer, "pool": pool,
                                           "store": store})
    trainer.train()
    assert trainer.reward_model is model and trainer.buffer is buffer
    assert len(buffer) == 400 and len(pool) == 400 and store.num_labels() == 4
    # The run closes the answers file it appended to.
    assert store._handle is None
    assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters(), strict=True))


def test_every_phase_of_a_run_is_timed_and_the_feedback_work_lies_inside_its_phase(tmp_path):
    fb = FeedbackConfig(sdp=SDPConfig(enabled=True),
                        reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1,
                                                       max_epochs=1),
                        queries=QueryConfig(budget=4, per_session=2, segment_length=10,
                                            pool_episodes=1),
                        schedule=ScheduleConfig(random_steps=200, unsup_steps=100,
                                                learning_steps=300, feedback_frequency=100,
                                                reset_updates=1))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", SAC, fb, tmp_path, logger,
                                          eval_every=10_000, eval_episodes=1, progress=False)
    trainer.train()
    t = trainer.timings
    for phase in ("random", "unsup", "pretrain", "agent_update", "feedback_phase",
                  "feedback_sessions", "reward_training", "relabel", "checkpoint", "eval"):
        assert t[phase] > 0, phase
    # Reward training and relabels run inside the sessions (the first session's included).
    assert t["reward_training"] + t["relabel"] <= t["feedback_sessions"] + 1e-6


@pytest.mark.parametrize("capacity, searched", [(None, False), (250, True)])
def test_exploration_rewards_every_sampled_state_with_its_knn_distance(tmp_path, capacity,
                                                                       searched):
    """Both ways of exploring give each update the brute-force bonus: the neighbour lookup
    (a buffer that cannot wrap) and the per-update search (250 rows: the 200 random steps
    and 100 exploration steps wrap it)."""
    fb = FeedbackConfig(sdp=SDPConfig(enabled=False),
                        reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                        queries=QueryConfig(budget=4),
                        # learning_steps=1: only the random steps and the exploration run here.
                        schedule=ScheduleConfig(random_steps=200, unsup_steps=100, learning_steps=1))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    buffer = None if capacity is None else make_agent_buffer(capacity, SAC.batch_size)
    trainer = HumanInTheLoopTrainer.build("dmc:cartpole-swingup", SAC, fb, tmp_path, logger,
                                          eval_every=10_000, progress=False,
                                          parts={"buffer": buffer})
    trainer.collect_random()
    seen, searches = [], []
    update, search = trainer.agent.update, trainer.bonus.knn_distance

    def spy_update(sample):
        stored = trainer.buffer.rows().get("observation").clone()  # a view, and rows wrap
        seen.append((sample.get("observation"), stored,
                     sample.get(("next", "intrinsic_reward")).squeeze(-1),
                     trainer.bonus.stats.std))
        return update(sample)

    def spy_search(states, stored):
        searches.append(len(stored))
        return search(states, stored)

    trainer.agent.update, trainer.bonus.knn_distance = spy_update, spy_search
    trainer.explore_unsupervised()
    assert len(seen) == 100 and bool(searches) == searched
    assert len(trainer.buffer) == (capacity or 300)
    k = trainer.bonus.k
    for states, stored, bonus, std in seen:
        # The (k+1)-th smallest distance: each sampled state is stored, at distance 0.
        # (in float64: float32 cdist on a large reference set rounds to about 1e-4).
        expected = torch.cdist(states.double(), stored.double()).sort(dim=1).values[:, k] / std
        torch.testing.assert_close(bonus, expected.float(), rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize("sdp", [True, False])
def test_the_reward_reads_inputs_standardised_by_the_random_steps_when_asked(tmp_path, sdp):
    trainer = _trainer(tmp_path, "dmc:cartpole-swingup", None, sdp=sdp)
    trainer.cfg = trainer.cfg.override(reward_model={"input_standardization": "random_steps"})
    trainer.collect_random()
    trainer.standardize_reward_inputs()
    rows = trainer.buffer.rows()
    x = torch.cat([rows["observation"], rows["action"]], -1)
    assert len(rows) == 500  # both arms get the same statistics: the same 500 random steps
    torch.testing.assert_close(trainer.reward_model.input_loc, x.mean(0))
    torch.testing.assert_close(trainer.reward_model.input_scale, x.std(0))
    plain = _trainer(tmp_path / "plain", "dmc:cartpole-swingup", None, sdp=sdp)
    plain.collect_random()
    plain.standardize_reward_inputs()
    assert torch.equal(plain.reward_model.input_scale, torch.ones(6))


@pytest.mark.parametrize("one_optimizer", [True, False])
def test_one_optimizer_carries_the_pretraining_adam_into_the_sessions(tmp_path, one_optimizer):
    trainer = _trainer(tmp_path, "dmc:cartpole-swingup", None)
    trainer.cfg = trainer.cfg.override(sdp={"pretrain_max_epochs": 2, "pretrain_target_mse": 1e-12},
                                       reward_model={"one_optimizer": one_optimizer})
    trainer.collect_random()
    trainer.pretrain_reward()
    state = trainer.reward_optim.state
    first = next(iter(trainer.reward_model.parameters()))
    if one_optimizer:  # 2 epochs of 500 rows in batches of 128: 8 steps, kept for the sessions
        assert int(state[first]["step"]) == 8
    else:
        assert not state  # pre-training stepped an Adam of its own


def _counted_baseline(tmp_path, monkeypatch, **schedule):
    """A small PEBBLE run whose critic resets, updates and sessions are counted: the
    updates made before each reset, and (env step, updates made) at each session."""
    fb = FeedbackConfig(sdp=SDPConfig(enabled=False),
                        reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1,
                                                       max_epochs=1),
                        queries=QueryConfig(budget=4, per_session=2, segment_length=10,
                                            pool_episodes=1),
                        schedule=ScheduleConfig(random_steps=100, unsup_steps=0,
                                                feedback_frequency=100, reset_updates=3,
                                                **schedule))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", SAC, fb, tmp_path, logger,
                                          eval_every=10_000, eval_episodes=1, progress=False)
    resets, updates, sessions = [], [], []
    reset, step, session = trainer.agent.reset_critic, trainer.agent_step, trainer.feedback_session

    def counted_reset():
        resets.append(len(updates))
        return reset()

    def counted_step(batch):
        updates.append(1)
        return step(batch)

    def counted_session():
        sessions.append((trainer.step, len(updates)))
        return session()

    monkeypatch.setattr(trainer.agent, "reset_critic", counted_reset)
    monkeypatch.setattr(trainer, "agent_step", counted_step)
    monkeypatch.setattr(trainer, "feedback_session", counted_session)
    return trainer, resets, updates, sessions


@pytest.mark.parametrize("critic_reset", [True, False])
def test_pebbles_critic_is_reset_after_its_first_session_only_when_asked(tmp_path, monkeypatch,
                                                                        critic_reset):
    trainer, resets, updates, _ = _counted_baseline(tmp_path, monkeypatch, learning_steps=200,
                                                    critic_reset=critic_reset)
    trainer.train()
    assert trainer.sessions == 2
    # One reset, right after the first session and before any update; then its 3 updates.
    assert resets == ([0] if critic_reset else [])
    assert len(updates) == 200 + (3 if critic_reset else 0)


def test_a_baselines_warmup_resets_the_critic_and_learns_before_its_first_session(
        tmp_path, monkeypatch):
    trainer, resets, updates, sessions = _counted_baseline(
        tmp_path, monkeypatch, learning_steps=300, critic_reset=False, warmup_steps=100)
    trainer.train()
    # One reset before any update, as SDP's phase starts, and its 3 updates; then one update
    # per warm-up step, the first session after the 100 random and 100 warm-up steps, the
    # next a feedback period later, and no reset after the first session (critic_reset).
    assert resets == [0]
    assert sessions[:2] == [(200, 103), (300, 203)]
    assert len(updates) == 303
    assert len(trainer.pool) == 400  # the random, warm-up and feedback steps (paper pool)
    assert trainer.timings["warmup"] > 0


def test_warmup_steps_belong_to_the_baselines():
    with pytest.raises(ValueError, match="schedule.agent_update_steps"):
        FeedbackConfig(sdp=SDPConfig(enabled=True), schedule=ScheduleConfig(warmup_steps=10))
    with pytest.raises(ValueError, match="warmup_steps must be"):
        ScheduleConfig(warmup_steps=-1)
    with pytest.raises(ValueError, match="whole learning window"):
        ScheduleConfig(learning_steps=5000, warmup_steps=5000)
    with pytest.raises(ValueError, match="at least one segment"):
        FeedbackConfig(queries=QueryConfig(baseline_pool="online", segment_length=50),
                       schedule=ScheduleConfig(warmup_steps=20))
