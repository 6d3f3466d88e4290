"""experiments/diagnostics/refit_reward.py refuses a run that did not run this code's cpu presets: its
replay would rebuild another trainer than the run's."""

import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "diagnostics"))
import refit_reward  # noqa: E402  (experiments/diagnostics/ is a folder of scripts)


def test_a_run_of_other_settings_is_refused_with_the_fix(tmp_path):
    from sdp_torchrl.agents import sac_preset
    from sdp_torchrl.loop import feedback_preset

    fb = refit_reward._plain(feedback_preset("dmc:cartpole-swingup", "preference", sdp=True,
                                             scale="cpu"))
    sac = refit_reward._plain(sac_preset("dmc:cartpole-swingup", "preference", "cpu"))
    config = {"env_id": "dmc:cartpole-swingup", "feedback": "preference", "sdp": True,
              "seed": 0, "code_version": "abc", "resolved_feedback": fb, "resolved_sac": sac}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    cfg, got_fb, _ = refit_reward._config(tmp_path)  # the presets themselves: accepted
    assert got_fb.sdp.enabled and cfg["seed"] == 0
    fb["queries"]["budget"] = 100
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(SystemExit, match="checkout of its code_version \\(abc\\)"):
        refit_reward._config(tmp_path)
