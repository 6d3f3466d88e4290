import pytest

from sdp_torchrl import TASKS
from sdp_torchrl.agents import SACConfig, sac_preset


def test_shared_values_follow_tab_sac_hyperparams_same():
    cfg = sac_preset("dmc:walker-walk")
    assert cfg.gamma == 0.99
    assert cfg.alpha_lr == 1e-4
    assert cfg.actor_betas == cfg.critic_betas == cfg.alpha_betas == (0.9, 0.999)
    assert cfg.tau == 0.005
    assert cfg.actor_update_freq == 1
    assert cfg.target_update_freq == 2
    assert cfg.init_temperature == 0.1
    assert cfg.updates_per_step == 1


@pytest.mark.parametrize(
    ("env_id", "experiment", "hidden", "batch", "lr", "steps"),
    [
        # tab:SAC_env_specific_hyperparams, DMControl block
        ("dmc:cartpole-swingup", "preference", (256, 256), 512, 1e-4, 500_000),
        ("dmc:walker-walk", "preference", (1024, 1024), 1024, 5e-4, 500_000),
        ("dmc:cheetah-run", "preference", (1024, 1024), 1024, 5e-5, 1_000_000),
        ("dmc:cheetah-run", "scalar", (1024, 1024), 1024, 1e-4, 1_000_000),
        ("dmc:quadruped-walk", "preference", (1024, 1024), 1024, 1e-4, 1_000_000),
        # Meta-World block
        ("metaworld:hammer", "preference", (256, 256, 256), 512, 3e-4, 1_000_000),
        ("metaworld:door-lock", "preference", (256, 256, 256), 512, 3e-4, 500_000),
        ("metaworld:window-open", "preference", (256, 256, 256), 512, 3e-4, 500_000),
        # tab:SAC_hyperparams_human
        ("dmc:cartpole-swingup", "human", (1024, 1024), 1024, 1e-4, 300_000),
        ("dmc:pendulum-swingup", "human", (1024, 1024), 1024, 1e-4, 300_000),
    ],
)
def test_paper_presets_match_the_tables(env_id, experiment, hidden, batch, lr, steps):
    cfg = sac_preset(env_id, experiment, "paper")
    assert cfg.hidden_sizes == hidden
    assert cfg.batch_size == batch
    assert cfg.actor_lr == cfg.critic_lr == lr
    assert cfg.total_steps == steps
    assert cfg.scale == "paper" and cfg.note == ""


@pytest.mark.parametrize("env_id", sorted(TASKS))
def test_cpu_presets_are_small_and_say_so(env_id):
    cfg = sac_preset(env_id, "preference", "cpu")
    assert cfg.scale == "cpu"
    assert max(cfg.hidden_sizes) <= 256 and cfg.batch_size <= 256
    assert "cpu scale" in cfg.note and "paper" in cfg.note


def test_human_preset_only_for_the_human_study_tasks():
    with pytest.raises(ValueError, match="human study"):
        sac_preset("dmc:walker-walk", "human")


def test_bad_experiment_and_scale():
    with pytest.raises(ValueError, match="experiment"):
        sac_preset("dmc:walker-walk", "imitation")
    with pytest.raises(ValueError, match="scale"):
        sac_preset("dmc:walker-walk", "preference", "tiny")


def test_override_checks_names_and_converts_lists():
    cfg = SACConfig().override(hidden_sizes=[64, 64], batch_size=32)
    assert cfg.hidden_sizes == (64, 64) and cfg.batch_size == 32
    with pytest.raises(ValueError, match="batchsize"):
        SACConfig().override(batchsize=3)
