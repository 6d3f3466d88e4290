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
    with pytest.raises(SystemExit, match="checkout of its code \\(abc\\)"):
        refit_reward._config(tmp_path)
    config["code_commit"] = "0123abcd"  # runs since code_commit name the commit to check out
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(SystemExit, match="checkout of its code \\(0123abcd\\)"):
        refit_reward._config(tmp_path)


def test_a_run_with_overrides_is_rebuilt_with_them(tmp_path):
    from sdp_torchrl.agents import sac_preset
    from sdp_torchrl.loop import feedback_preset

    preset = feedback_preset("dmc:cartpole-swingup", "preference", sdp=True, scale="cpu")
    fb = refit_reward._plain(preset.override(queries={"sampling": "disagreement"}))
    sac = refit_reward._plain(sac_preset("dmc:cartpole-swingup", "preference", "cpu"))
    config = {"env_id": "dmc:cartpole-swingup", "feedback": "preference", "sdp": True,
              "seed": 0, "code_version": "abc", "resolved_feedback": fb, "resolved_sac": sac,
              "fb": {"queries": {"sampling": "disagreement", "budget": None}}, "sac": {"tau": None}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    _, got_fb, _ = refit_reward._config(tmp_path)
    assert got_fb.queries.sampling == "disagreement"


def test_a_pair_replaces_a_query_by_two_shown_segments_with_the_oracles_label():
    import torch
    from tensordict import TensorDict

    def segments(returns):  # [3] queries of 2-step segments whose steps pay returns / 2
        reward = torch.tensor(returns).view(3, 1, 1).expand(3, 2, 1) / 2
        return TensorDict({"observation": reward.expand(3, 2, 5).clone(), "reward": reward.clone(),
                           "action": torch.zeros(3, 2, 1)}, batch_size=[3, 2])

    labels = TensorDict({"segment_0": segments([1.0, 2.0, 3.0]), "segment_1": segments([4.0, 5.0, 6.0]),
                         "label": torch.tensor([1.0, 1.0, 1.0]), "query_id": torch.arange(3)},
                        batch_size=[3])
    sessions = torch.tensor([1, 1, 2])
    got, got_sessions = refit_reward.with_pairs(labels, sessions, [("2.1", "0.0")])
    # Query 2 now shows its segment 1 (return 6) against query 0's segment 0 (return 1).
    assert got["segment_0", "reward"][2].sum() == 6.0 and got["segment_1", "reward"][2].sum() == 1.0
    assert got["label"].tolist() == [1.0, 1.0, 0.0]  # σ0 wins: the oracle's label
    assert torch.equal(got[:2]["segment_0", "reward"], labels[:2]["segment_0", "reward"])
    assert torch.equal(got_sessions, sessions) and labels["label"][2] == 1.0  # input untouched
    for bad, message in ((("3.0", "0.0"), "has 3 labels"), (("26", "0.0"), "LABEL.SEGMENT"),
                         (("0.2", "1.0"), "LABEL.SEGMENT"), (("0.0", "2.1"), "session 2, after")):
        with pytest.raises(SystemExit, match=message):
            refit_reward.with_pairs(labels, sessions, [bad])
    # A second pair reads the run's segments, not the first pair's replacement.
    twice, _ = refit_reward.with_pairs(labels, sessions, [("1.0", "0.1"), ("2.0", "1.1")])
    assert twice["segment_1", "reward"][2].sum() == 5.0  # label 1's own segment 1, not 4
