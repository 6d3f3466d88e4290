from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest
import torch

from sdp_torchrl.envs import make_env
from sdp_torchrl.human import ClipRenderer, RecordPhysicsState, physics_states, study_texts


@pytest.mark.parametrize("env_id", ["dmc:cartpole-swingup", "dmc:pendulum-swingup"])
def test_state_from_observation_matches_the_recorded_physics_state(env_id):
    env = make_env(env_id, seed=3)
    env.append_transform(RecordPhysicsState())
    rollout = env.rollout(15)
    recorded = rollout.get("physics_state")
    recovered = physics_states(env_id, rollout.exclude("physics_state"))
    assert recovered.shape == recorded.shape
    # Angles agree modulo 2π; everything else exactly (up to float32 observations).
    diff = recovered - recorded
    angle = 0 if env_id.endswith("pendulum-swingup") else 1
    diff[:, angle] = torch.remainder(diff[:, angle] + np.pi, 2 * np.pi) - np.pi
    assert diff.abs().max() < 1e-5
    assert torch.equal(physics_states(env_id, rollout), recorded.double())


def test_tasks_whose_observation_lacks_the_state_need_physics_state():
    segment = make_env("dmc:walker-walk").rollout(2)
    with pytest.raises(ValueError, match="physics_state"):
        physics_states("dmc:walker-walk", segment)


def test_clip_is_an_h264_mp4_with_one_frame_per_step_at_the_chosen_rate(tmp_path):
    renderer = ClipRenderer("dmc:cartpole-swingup", size=64, fps=25, speed=2.0)
    segment = make_env("dmc:cartpole-swingup").rollout(5)
    try:
        frames = renderer.frames(segment)
        path = renderer.write(segment, tmp_path / "clip.mp4")
    finally:
        renderer.close()
    assert frames.shape == (5, 64, 64, 3) and frames.dtype == np.uint8
    meta = iio.immeta(path, plugin="pyav") if _has_pyav() else iio.immeta(path)
    assert meta.get("codec") in ("h264", "libx264")
    assert meta["fps"] == pytest.approx(50.0)
    decoded = iio.imread(path)
    assert decoded.shape == (5, 64, 64, 3)
    # Different states give different pictures (the clip is not a still).
    assert np.abs(frames[0].astype(int) - frames[-1]).sum() > 0 or \
        not torch.allclose(segment["observation"][0], segment["observation"][-1])


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def test_paper_texts_and_user_replacements(tmp_path):
    cartpole = study_texts("dmc:cartpole-swingup")
    assert cartpole.instructions[0] == "Pole is attached to a cart."
    assert len(cartpole.advice) == 3 and "falls over" in cartpole.advice[2]
    assert len(study_texts("dmc:pendulum-swingup").advice) == 2
    own = tmp_path / "advice.txt"
    own.write_text("# my advice\nKeep the pole up.\n\nDo not spin.\n")
    assert study_texts("dmc:cartpole-swingup", advice_file=own).advice == (
        "Keep the pole up.", "Do not spin.")
