import hashlib
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sdp_torchrl import make_env
from sdp_torchrl.agents import SACAgent, sac_preset
from sdp_torchrl.feedback import FeedbackStore, Teacher
from sdp_torchrl.loop import FeedbackConfig, QueryConfig, RewardModelConfig, ScheduleConfig
from sdp_torchrl.methods._deep_tamer import (
    DeepTAMERConfig,
    DeepTAMERTrainer,
    GreedyRewardAgent,
    QValueTeacher,
    deep_tamer_feedback,
    load_sac_agent,
)
from sdp_torchrl.rewards import RewardEnsemble
from sdp_torchrl.training import RunLogger, evaluate

from ..recipes.conftest import compose_config, load_recipe

ENV = "dmc:pendulum-swingup"  # observation 3, action 1
SAC = sac_preset(ENV, "scalar", "cpu").override(hidden_sizes=(16, 16), batch_size=16)


@pytest.fixture(scope="module")
def oracle_dir(tmp_path_factory):
    """A real (tiny) run of the oracle recipe: the checkpoint layout the teacher reads."""
    run_dir = tmp_path_factory.mktemp("sac_oracle")
    cfg = compose_config("sac", [
        f"env_id={ENV}", "experiment=scalar", "sac.hidden_sizes=[16,16]", "sac.batch_size=16",
        "total_steps=100", "random_steps=50", "eval_every=100", "eval_episodes=1",
        "checkpoint_every=100", "log_every=100", "wandb.mode=disabled", f"run_dir={run_dir}"])
    load_recipe("sac").run(cfg)
    return run_dir


def _q_by_hand(loss_state, obs, act, critic):
    """Q of one critic from the raw checkpoint tensors: Linear-ReLU-Linear-ReLU-Linear."""
    x = torch.cat([obs, act], -1)
    prefix = "qvalue_network_params.module."
    for layer in ("0", "2", "4"):
        w = loss_state[prefix + layer + ".weight"][critic]
        b = loss_state[prefix + layer + ".bias"][critic]
        x = x @ w.T + b
        if layer != "4":
            x = x.clamp_min(0)
    return x.squeeze(-1)


def _segments(b, t, seed=0):
    g = torch.Generator().manual_seed(seed)
    seg = TensorDict(observation=torch.randn(b, t, 3, generator=g),
                     action=torch.rand(b, t, 1, generator=g) * 2 - 1,
                     reward=torch.zeros(b, t, 1), batch_size=[b, t])
    return TensorDict(segment=seg, batch_size=[b])


@pytest.mark.parametrize("reduce", ["mean", "min"])
def test_teacher_rates_by_the_checkpoints_q(oracle_dir, reduce):
    loss_state = torch.load(oracle_dir / "checkpoint" / "state.pt", weights_only=False)["agent"]["loss"]
    teacher = QValueTeacher(oracle_dir, reduce=reduce)
    assert isinstance(teacher, Teacher) and teacher.kind == "scalar" and teacher.name == "q_value"
    queries = _segments(5, 3)
    out = teacher.answer(queries)
    seg = queries["segment"]
    q = torch.stack([_q_by_hand(loss_state, seg["observation"], seg["action"], i)
                     for i in range(2)], -1)
    q = q.mean(-1) if reduce == "mean" else q.amin(-1)
    expected = q.sum(-1)  # summed over the T steps of the segment
    assert out["rating"].dtype == torch.float32 and out["mask"].dtype == torch.bool
    assert out.batch_size == torch.Size([5]) and bool(out["mask"].all())
    torch.testing.assert_close(out["rating"], expected)
    # The two critics differ, so mean and min are different answers.
    assert not torch.allclose(_q_by_hand(loss_state, seg["observation"], seg["action"], 0),
                              _q_by_hand(loss_state, seg["observation"], seg["action"], 1))


def test_loaded_agent_is_the_checkpoint_not_a_fresh_one(oracle_dir):
    loaded = load_sac_agent(oracle_dir / "checkpoint", env_id=ENV)
    assert loaded.cfg.hidden_sizes == (16, 16)
    queries = _segments(4, 1, seed=1)
    fresh = QValueTeacher(SACAgent(SAC, 3, loaded.action_spec)).answer(queries)["rating"]
    from_file = QValueTeacher(oracle_dir / "checkpoint" / "state.pt").answer(queries)["rating"]
    torch.testing.assert_close(QValueTeacher(loaded).answer(queries)["rating"], from_file)
    assert not torch.allclose(fresh, from_file)


def test_missing_or_foreign_checkpoint_fails_clearly(oracle_dir, tmp_path):
    with pytest.raises(FileNotFoundError, match="python recipes/sac.py"):
        load_sac_agent(tmp_path)
    with pytest.raises(ValueError, match="not of dmc:cartpole-swingup"):
        load_sac_agent(oracle_dir, env_id="dmc:cartpole-swingup")


def test_feedback_schedule_is_per_pair_with_segment_size_times_the_budget():
    fb = FeedbackConfig(queries=QueryConfig(kind="scalar", budget=60, per_session=20,
                                            segment_length=50),
                        schedule=ScheduleConfig(unsup_steps=9000))
    out = deep_tamer_feedback(fb, segment_size=50)
    assert (out.queries.segment_length, out.queries.budget, out.queries.per_session,
            out.schedule.unsup_steps) == (1, 3000, 1000, 0)
    assert out.queries.kind == "scalar" and out.reward_model == fb.reward_model


def _linear_reward(slope: float) -> RewardEnsemble:
    """r̂(s, a) = slope·a for both members (the observation weights are zero)."""
    model = RewardEnsemble(3, 1, num_members=2, hidden_sizes=(), output_activation="identity")
    with torch.no_grad():
        model.layers[0].weight.zero_()
        model.layers[0].weight[:, 3, 0] = slope * torch.tensor([0.5, 1.5])  # mean = slope
        model.layers[0].bias.zero_()
    return model


def _greedy_action(agent, obs):
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        return agent.actor(TensorDict(observation=obs, batch_size=obs.shape[:1]))["action"]


@pytest.mark.parametrize("slope", [2.0, -2.0])
def test_greedy_agent_moves_toward_the_reward_maximising_action(slope):
    torch.manual_seed(0)
    model = _linear_reward(slope)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    spec = Bounded(low=-1.0, high=1.0, shape=(1,))
    agent = GreedyRewardAgent(SAC.override(actor_lr=1e-3), 3, spec, model)
    obs = torch.randn(64, 3)
    start = _greedy_action(agent, obs)
    assert start.abs().mean() < 0.5
    for _ in range(300):
        out = agent.update(TensorDict(observation=torch.randn(16, 3), batch_size=[16]))
    end = _greedy_action(agent, obs)
    # The maximiser is the bound on the side of the slope.
    assert (torch.sign(end) == torch.sign(torch.tensor(slope))).all()
    assert (end * slope).mean() > (start * slope).mean() + 0.5
    assert float(out["learned_reward"]) > 0
    for k, v in model.state_dict().items():
        assert torch.equal(v, before[k])
    assert all(p.grad is None for p in model.parameters())


def test_greedy_agent_state_round_trip_and_reward_key():
    model = _linear_reward(1.0)
    spec = Bounded(low=-1.0, high=1.0, shape=(1,))
    agent = GreedyRewardAgent(SAC, 3, spec, model)
    for _ in range(5):
        agent.update(TensorDict(observation=torch.randn(16, 3), batch_size=[16]))
    other = GreedyRewardAgent(SAC, 3, spec, model)
    other.load_state_dict(agent.state_dict())
    obs = torch.randn(8, 3)
    torch.testing.assert_close(_greedy_action(other, obs), _greedy_action(agent, obs))
    assert other.num_updates == 5 and torch.equal(other.log_alpha, agent.log_alpha)
    agent.reset_critic()  # no critic: nothing to reset, nothing breaks
    agent.set_reward_key("intrinsic_reward")
    with pytest.raises(ValueError, match="unsup_steps=0"):
        agent.update(TensorDict(observation=torch.randn(4, 3), batch_size=[4]))


TINY_FB = FeedbackConfig(reward_model=RewardModelConfig(max_epochs=3, hidden_sizes=(16, 16)),
                         queries=QueryConfig(kind="scalar", budget=40, per_session=8,
                                             segment_length=1, pool_episodes=2),
                         schedule=ScheduleConfig(feedback_frequency=200, random_steps=600,
                                                 unsup_steps=0, learning_steps=1000,
                                                 reset_updates=5))


def _trainer(tmp_path, fb=TINY_FB, **kwargs):
    return DeepTAMERTrainer.build(ENV, SAC, fb, tmp_path, RunLogger(tmp_path, {}, wandb_mode="disabled"),
                                  eval_every=800, eval_episodes=1, progress=False,
                                  **kwargs)


def test_smoke_run_from_the_oracle_checkpoint(oracle_dir, tmp_path):
    trainer = _trainer(tmp_path, method_cfg=DeepTAMERConfig(teacher_checkpoint=str(oracle_dir)))
    assert isinstance(trainer.agent, GreedyRewardAgent) and trainer.agent.reward_model is trainer.reward_model
    assert isinstance(trainer.teacher, QValueTeacher)
    summary = trainer.train()
    assert summary["steps"] == 1600 and summary["labels"] == 40 and summary["sessions"] == 5
    store = FeedbackStore(tmp_path / "feedback")
    assert {a["teacher"] for a in store.answers()} == {"q_value"}
    data = store.training_set("scalar")
    assert data["segment"].batch_size == torch.Size([40, 1])
    # The stored ratings are the oracle's Q at the stored pairs.
    torch.testing.assert_close(data["rating"], QValueTeacher(oracle_dir).answer(data)["rating"])


def test_trainer_refuses_without_a_teacher_or_with_exploration(oracle_dir, tmp_path):
    with pytest.raises(ValueError, match="recipes/sac.py"):
        _trainer(tmp_path / "a")
    with pytest.raises(FileNotFoundError, match="recipes/sac.py"):
        _trainer(tmp_path / "b", method_cfg=DeepTAMERConfig(teacher_checkpoint=str(tmp_path)))
    with pytest.raises(ValueError, match="unsup_steps=0"):
        _trainer(tmp_path / "c", fb=TINY_FB.override(schedule={"unsup_steps": 100}),
                 teacher=QValueTeacher(load_sac_agent(oracle_dir)))


COMMITTED_TEACHER = (Path(__file__).resolve().parents[2] / "results" / "archive" / "teachers"
                     / "sac_oracle_cartpole-swingup_seed0")
TEACHER_SHA256 = "b4fd6878a76bcff7385a209f76edee691de0a10e678469a433550ffa7e462f3c"  # its README


def test_the_committed_cartpole_teacher_is_the_trained_oracle():
    """The committed teacher of the Deep TAMER rows (and the high-quality ablation's policy)
    is the file those results used, it loads, and its actor swings the pole up (an untrained
    actor scores below 100)."""
    state = (COMMITTED_TEACHER / "checkpoint" / "state.pt").read_bytes()
    assert hashlib.sha256(state).hexdigest() == TEACHER_SHA256, "the committed teacher changed"
    agent = load_sac_agent(COMMITTED_TEACHER, env_id="dmc:cartpole-swingup")
    env = make_env("dmc:cartpole-swingup", seed=0)
    try:
        scores, _ = evaluate(env, agent.actor, num_episodes=1)
    finally:
        env.close()
    assert scores["eval/score"] > 700  # 849.4 when committed; 850.5 in its summary.json
