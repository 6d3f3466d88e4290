"""``--config-name human``: the study's presets and a HumanTeacher, without training."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir

from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.recipes import make_human_teacher, register_resolvers

RECIPES = Path(__file__).resolve().parents[2] / "recipes"


def test_human_config_builds_a_human_teacher_with_the_study_budget(tmp_path):
    register_resolvers()
    with initialize_config_dir(str(RECIPES / "configs"), version_base="1.3"):
        cfg = compose("human", overrides=["human.port=0", "human.practice_pairs=0",
                                          "human.participant=p07", "sdp=true"])
    assert cfg.fb.queries.teacher == "human" and cfg.experiment == "human"
    assert "p07" in cfg.run_dir
    fb = feedback_preset(cfg.env_id, cfg.feedback, sdp=cfg.sdp, scale=cfg.scale,
                         human=cfg.experiment == "human")
    assert (fb.queries.budget, fb.queries.per_session) == (48, 8)
    teacher = make_human_teacher(cfg, tmp_path)
    try:
        assert teacher.name == "human:p07" and teacher.server.running
        assert teacher.url.startswith("http://127.0.0.1:")
    finally:
        teacher.close()
