"""The learning window (``learning_steps``), block collection (``frames_per_batch``) and the
actor's std parametrisation (``actor_scale``): the pieces of the cpu preset that let a run
learn (results/archive/effect_bisection.md)."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from sdp_torchrl.agents import SACConfig, sac_preset
from sdp_torchrl.agents._sac import make_actor
from sdp_torchrl.envs import make_env
from sdp_torchrl.loop import (
    FeedbackConfig,
    HumanInTheLoopTrainer,
    QueryConfig,
    RewardModelConfig,
    ScheduleConfig,
    SDPConfig,
    feedback_preset,
)
from sdp_torchrl.training import RunLogger


def test_run_length_is_random_plus_exploration_plus_learning():
    fb = FeedbackConfig(schedule=ScheduleConfig(random_steps=5_000, unsup_steps=2_000,
                                                learning_steps=30_000))
    assert fb.run_length() == 37_000
    # A different data amount leaves the learning window as it is.
    assert fb.override(schedule={"random_steps": 15_000}).run_length() == 47_000


@pytest.mark.parametrize("env_id", [*(f"dmc:{t}" for t in ("cartpole-swingup", "walker-walk",
                                                            "cheetah-run", "quadruped-walk")),
                                    "metaworld:hammer", "metaworld:door-lock"])
def test_a_preset_run_is_as_long_as_its_sac_table_says(env_id):
    """learning_steps is the one length of a feedback run; the presets derive it so that the
    paper's runs (and Meta-World's cpu runs) are their SAC table's total_steps long."""
    for scale in ("paper", "cpu"):
        fb = feedback_preset(env_id, "preference", scale=scale)
        sac_steps = sac_preset(env_id, "preference", scale).total_steps
        if scale == "paper" or env_id.startswith("metaworld"):
            assert fb.run_length() == sac_steps
        else:  # cpu DMControl: a fixed learning window after the random steps
            assert fb.schedule.learning_steps == 100_000
    human = feedback_preset("dmc:cartpole-swingup", "preference", human=True)
    assert human.run_length() == sac_preset("dmc:cartpole-swingup", "human").total_steps == 300_000


@pytest.mark.parametrize("steps", [0, -5, None])
def test_learning_steps_that_are_not_a_positive_count_are_refused(steps):
    with pytest.raises(ValueError, match="learning_steps must be a positive"):
        FeedbackConfig(schedule=ScheduleConfig(learning_steps=steps))


def test_the_cpu_cartpole_preset_standardises_the_reward_inputs_and_says_why():
    for sdp in (True, False):
        fb = feedback_preset("dmc:cartpole-swingup", "preference", sdp=sdp, scale="cpu")
        assert fb.schedule.learning_steps == 100_000
        # Sessions every 5% of the window, as the paper's 20000 of about 450k.
        assert fb.schedule.feedback_frequency == 5_000
        assert fb.schedule.unsup_steps == 0 and fb.reward_model.feedback_activation == "tanh"
        # Both arms: results/archive/effect_bisection.md, steps 19-21.
        assert fb.reward_model.input_standardization == "random_steps"
        assert fb.run_length() == 150_000
        # The budget is spent in the first 40% of the window.
        sessions = math.ceil(fb.queries.budget / fb.queries.per_session)
        assert sessions * fb.schedule.feedback_frequency <= 0.4 * fb.schedule.learning_steps
        assert "tanh" in fb.note and "exploration" in fb.note and "standardised" in fb.note
        assert "5% of the learning window" in fb.note
        assert "spent by learning step 30000 of 100000" in fb.note
    # Ratings and a human teacher read standardised inputs too, over the same window, but
    # keep the unbounded output and the exploration phase.
    scalar = feedback_preset("dmc:cartpole-swingup", "scalar", sdp=True, scale="cpu")
    human = feedback_preset("dmc:cartpole-swingup", "preference", sdp=True, scale="cpu", human=True)
    for fb in (scalar, human):
        assert fb.reward_model.input_standardization == "random_steps" and "standardised" in fb.note
        assert fb.schedule.learning_steps == 100_000 and fb.schedule.feedback_frequency == 5_000
        assert fb.reward_model.feedback_activation == "leaky_relu"
        assert fb.schedule.unsup_steps == 2_000 and "tanh" not in fb.note
    assert "spent by learning step 25000 of 100000" in scalar.note and "not yet with a human" in human.note
    pendulum = feedback_preset("dmc:pendulum-swingup", "preference", scale="cpu", human=True)
    assert pendulum.reward_model.input_standardization == "none"
    assert "standardised" not in pendulum.note
    walker = feedback_preset("dmc:walker-walk", "preference", sdp=True, scale="cpu")
    assert walker.schedule.learning_steps == 100_000 and "100000 learning steps" in walker.note
    assert walker.schedule.feedback_frequency == 5_000
    # The paper preset keeps the paper's values.
    paper = feedback_preset("dmc:cartpole-swingup", "preference", sdp=True)
    # cartpole's paper run is 500k env steps: 50k random, 9k exploration, 441k learning.
    assert paper.schedule.learning_steps == 441_000 and paper.run_length() == 500_000
    assert paper.reward_model.feedback_activation == "leaky_relu"
    assert paper.schedule.unsup_steps == 9_000
    assert paper.reward_model.input_standardization == "none"


def test_the_cpu_sac_preset_collects_in_blocks_and_the_paper_preset_per_step():
    cpu = sac_preset("dmc:cartpole-swingup", "preference", "cpu")
    paper = sac_preset("dmc:cartpole-swingup", "preference", "paper")
    assert (cpu.frames_per_batch, cpu.target_update_freq, cpu.batch_size) == (1000, 1, 256)
    assert cpu.actor_scale == "biased_softplus"
    assert (paper.frames_per_batch, paper.target_update_freq) == (1, 2)
    assert paper.actor_scale == "bounded_tanh"
    assert "block collection" in cpu.note and "softplus" in cpu.note


@pytest.mark.parametrize("field, value, match", [
    ("actor_scale", "softplus", "actor_scale must be one of"),
    ("frames_per_batch", 0, "frames_per_batch must be a positive"),
    ("critic_loss", "huber", "critic_loss must be one of"),
])
def test_bad_sac_choices_are_refused(field, value, match):
    with pytest.raises(ValueError, match=match):
        SACConfig(**{field: value})


@pytest.mark.parametrize("scale, expected", [("bounded_tanh", math.exp(-1.5)),
                                             ("biased_softplus", 1.0)])
def test_the_actor_std_of_a_zero_output_is_the_parametrisations_initial_std(scale, expected):
    # bounded_tanh: log-std = -5 + 0.5·7·(tanh(0) + 1) = -1.5; biased softplus: softplus
    # shifted so that 0 maps to 1 (TorchRL's biased_softplus_1.0).
    env = make_env("dmc:cartpole-swingup")
    actor = make_actor(SACConfig(hidden_sizes=(8,), actor_scale=scale), 5, env.action_spec)
    last = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    out = actor.module[0](TensorDict({"observation": torch.randn(3, 5)}, [3]))
    torch.testing.assert_close(out["scale"], torch.full((3, 1), expected), atol=1e-4, rtol=0)


class _CountingTrainer(HumanInTheLoopTrainer):
    """Records the size of every collected batch of the policy phases."""

    def after_env_steps(self, batch):
        self.batches = [*getattr(self, "batches", []), batch.numel()]


def test_policy_phases_collect_in_blocks_and_sessions_stay_on_schedule(tmp_path):
    sac = SACConfig(hidden_sizes=(16, 16), batch_size=16, frames_per_batch=100)
    fb = FeedbackConfig(sdp=SDPConfig(enabled=True, pretrain_max_epochs=1),
                        reward_model=RewardModelConfig(max_epochs=2, hidden_sizes=(16,),
                                                       num_members=1),
                        queries=QueryConfig(budget=4, per_session=2, segment_length=10,
                                            pool_episodes=1),
                        schedule=ScheduleConfig(random_steps=200, unsup_steps=0, learning_steps=600,
                                                feedback_frequency=200, reset_updates=2))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = _CountingTrainer.build("dmc:pendulum-swingup", sac, fb, tmp_path, logger,
                                     eval_every=10_000, eval_episodes=1, progress=False)
    assert trainer.total_steps == 800  # 200 random + 0 exploration + 600 learning
    summary = trainer.train()
    assert summary["steps"] == 800
    # Agent update phase (200) and feedback phase (400), in blocks of 100 env steps.
    assert trainer.batches == [100] * 6
    # One update per env step of the learning window, plus the reset updates.
    assert trainer.agent.num_updates == 600 + fb.schedule.reset_updates
    sessions = [int(s) for s, k, _ in (line.split(",")[:3] for line in
                (tmp_path / "metrics.csv").read_text().splitlines()[1:])
                if k == "feedback/sessions"]
    assert sessions == [400, 600]  # the first session ends the agent update phase


def test_a_block_longer_than_the_feedback_frequency_is_cut_to_it(tmp_path):
    sac = SACConfig(hidden_sizes=(16, 16), batch_size=16, frames_per_batch=1000)
    fb = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                        queries=QueryConfig(budget=4),
                        schedule=ScheduleConfig(random_steps=100, unsup_steps=0, learning_steps=300,
                                                feedback_frequency=150))
    logger = RunLogger(tmp_path, {}, wandb_mode="disabled")
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", sac, fb, tmp_path, logger,
                                          progress=False)
    # 1000 is cut to the largest block that divides both the 300 steps and the 150-step
    # feedback frequency.
    assert trainer._block(300) == 50


def test_scalar_cartpole_keeps_an_unbounded_output_and_deep_tamer_too():
    # Ratings are not bounded to (-1, 1) (Deep TAMER's are Q* values, ~0-100): the tanh
    # output of the preference preset would saturate on them.
    from sdp_torchrl.methods import method_config, method_feedback_config

    scalar = feedback_preset("dmc:cartpole-swingup", "scalar", sdp=True, scale="cpu")
    assert scalar.reward_model.feedback_activation == "leaky_relu"
    assert scalar.schedule.unsup_steps == 2_000 and scalar.schedule.learning_steps == 100_000
    tamer = method_feedback_config("deep_tamer", scalar,
                                   method_config("deep_tamer", "dmc:cartpole-swingup", "cpu", {}))
    assert tamer.reward_model.feedback_activation == "leaky_relu"


def test_a_block_cut_far_below_the_preset_warns(tmp_path):
    sac = SACConfig(hidden_sizes=(16, 16), batch_size=16, frames_per_batch=1000)
    fb = FeedbackConfig(reward_model=RewardModelConfig(hidden_sizes=(16,), num_members=1),
                        queries=QueryConfig(budget=4),
                        schedule=ScheduleConfig(random_steps=100, unsup_steps=0, learning_steps=300,
                                                feedback_frequency=4096))
    trainer = HumanInTheLoopTrainer.build("dmc:pendulum-swingup", sac, fb, tmp_path,
                                          RunLogger(tmp_path, {}, wandb_mode="disabled"), progress=False)
    with pytest.warns(UserWarning, match="cut the 1000-step collection block to 8"):
        assert trainer._block(123_000) == 8


def test_the_critic_loss_reaches_sacloss():
    env = make_env("dmc:cartpole-swingup")
    from sdp_torchrl.agents import SACAgent

    for name in ("l2", "smooth_l1"):
        agent = SACAgent(SACConfig(hidden_sizes=(8,), critic_loss=name), 5, env.action_spec)
        assert agent.loss.loss_function == name
