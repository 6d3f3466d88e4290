"""Clips of query segments: simulator states -> frames -> browser-playable H.264 mp4."""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

from sdp_torchrl.envs import get_task, make_env

PHYSICS_KEY = "physics_state"
# 50-step segments shown in about 2 s (Appendix, Human Subject Study Details).
DEFAULT_FPS = 25


def _angle(cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    return torch.atan2(sin, cos)


def _cartpole_state(obs: torch.Tensor) -> torch.Tensor:
    # observation = [cart x, cos θ, sin θ, cart velocity, pole angular velocity]
    return torch.stack([obs[..., 0], _angle(obs[..., 1], obs[..., 2]), obs[..., 3], obs[..., 4]], -1)


def _pendulum_state(obs: torch.Tensor) -> torch.Tensor:
    # observation = [cos θ, sin θ, angular velocity]
    return torch.stack([_angle(obs[..., 0], obs[..., 1]), obs[..., 2]], -1)


# Tasks whose observation determines the whole MuJoCo state (qpos, qvel): their clips can be
# rendered from the stored observations alone, with no simulator state in the query pool.
_STATE_FROM_OBSERVATION = {
    "cartpole-swingup": _cartpole_state,
    "pendulum-swingup": _pendulum_state,
}


def physics_states(env_id: str, segment: TensorDictBase) -> torch.Tensor:
    """The MuJoCo states (``physics.get_state()`` layout) of a ``[T]`` or ``[B, T]`` segment.

    A segment that carries ``"physics_state"`` (recorded by :class:`RecordPhysicsState`) is
    used as is. Otherwise, for cartpole-swingup and pendulum-swingup (the human-study
    tasks), the state is recovered exactly from the observation.

    Args:
        env_id: the segment's task.
        segment: a segment with ``"observation"`` and maybe ``"physics_state"``.

    Raises:
        ValueError: the segment has no stored state and the task's observation does not
            determine it.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> seg = TensorDict(observation=torch.tensor([[0.0, 1.0, 0.0, 0.5, 0.0]]),
        ...                  batch_size=[1])
        >>> physics_states("dmc:cartpole-swingup", seg).tolist()
        [[0.0, 0.0, 0.5, 0.0]]
    """
    if PHYSICS_KEY in segment.keys():
        return segment.get(PHYSICS_KEY).double()
    name = get_task(env_id).short_name
    if name not in _STATE_FROM_OBSERVATION:
        raise ValueError(
            f"cannot render {env_id}: its segments carry no {PHYSICS_KEY!r} and its "
            "observation does not determine the simulator state. Append RecordPhysicsState() "
            f"to the training env and store {PHYSICS_KEY!r} in the query pool (extra_keys).")
    return _STATE_FROM_OBSERVATION[name](segment.get("observation").double())


class RecordPhysicsState(Transform):
    """Writes the DMControl simulator state into every transition as ``"physics_state"``.

    With it, a query pool built with ``extra_keys=("physics_state",)`` can re-render any
    segment later, at any size, for any task. The state of a root entry is the one its
    ``observation`` was taken in.

    Examples:
        >>> from sdp_torchrl.envs import make_env
        >>> env = make_env("dmc:pendulum-swingup")
        >>> env.append_transform(RecordPhysicsState())
        TransformedEnv(...)
        >>> env.rollout(3)["physics_state"].shape
        torch.Size([3, 2])
    """

    def __init__(self) -> None:
        super().__init__(in_keys=[], out_keys=[PHYSICS_KEY])

    def _state(self) -> torch.Tensor:
        physics = self.parent.base_env._env.physics
        return torch.as_tensor(physics.get_state().copy(), dtype=torch.float64)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(PHYSICS_KEY, self._state())
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset.set(PHYSICS_KEY, self._state())
        return tensordict_reset

    def transform_observation_spec(self, observation_spec):
        from torchrl.data import Unbounded

        size = self.parent.base_env._env.physics.get_state().shape[0]
        observation_spec[PHYSICS_KEY] = Unbounded(shape=(size,), dtype=torch.float64)
        return observation_spec


def write_mp4(path: str | Path, frames: Sequence[np.ndarray], fps: float = DEFAULT_FPS) -> Path:
    """Encodes ``(H, W, 3)`` uint8 frames as an H.264 / yuv420p mp4 that browsers play.

    The file is written beside ``path`` and renamed into place, so a reader never sees half
    a clip. Frame sides should be multiples of 16 (ffmpeg's macro block); others are padded.

    Args:
        path: the ``.mp4`` to write.
        frames: the frames, in order.
        fps: frames per second of playback.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.mp4")
    # yuv420p + faststart: the profile every browser decodes, playable before fully loaded.
    writer = imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=16,
                                ffmpeg_log_level="error", output_params=["-movflags", "+faststart"])
    try:
        for frame in frames:
            writer.append_data(np.asarray(frame, dtype=np.uint8))
    finally:
        writer.close()
    os.chmod(tmp, 0o600)  # a participant's clips are nobody else's business on the machine
    os.replace(tmp, path)
    return path


class ClipRenderer:
    """Renders query segments of one task to mp4 clips.

    Args:
        env_id: the task (a DMControl id; the states are set on its physics).
        size: frame side in pixels (a multiple of 16 keeps H.264 unpadded).
        fps: playback rate of a clip at ``speed`` 1 (25: a 50-step segment lasts 2 s).
        speed: playback speed factor (2 plays twice as fast).
        camera_id: DMControl camera.

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> renderer = ClipRenderer("dmc:pendulum-swingup", size=32)
        >>> seg = TensorDict(observation=torch.tensor([[1.0, 0.0, 0.0]] * 3), batch_size=[3])
        >>> renderer.frames(seg).shape
        (3, 32, 32, 3)
    """

    def __init__(self, env_id: str, *, size: int = 256, fps: float = DEFAULT_FPS,
                 speed: float = 1.0, camera_id: int = 0) -> None:
        if get_task(env_id).suite.name != "dmc":
            raise NotImplementedError(f"clips are rendered for DMControl tasks only, not {env_id}.")
        if size < 16 or fps <= 0 or speed <= 0:
            raise ValueError(f"need size >= 16, fps > 0 and speed > 0; got {size}, {fps}, {speed}.")
        self.env_id, self.size, self.camera_id = env_id, int(size), int(camera_id)
        self.fps = float(fps) * float(speed)
        self._env = None
        self._closed = False
        # dm_control binds an EGL context to the thread that created it: all rendering,
        # and the context's release, happen on this one worker thread, whoever calls.
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sdp-render")

    def _physics(self):
        if self._env is None:  # built on first use: EGL setup takes a moment
            self._env = make_env(self.env_id, seed=0, render_size=self.size)
            self._env.reset()
        return self._env.base_env._env.physics

    def _render(self, states: np.ndarray) -> np.ndarray:
        physics = self._physics()
        frames = []
        for state in states:
            with physics.reset_context():  # recomputes positions of the bodies for rendering
                physics.set_state(state)
            frames.append(physics.render(height=self.size, width=self.size,
                                         camera_id=self.camera_id))
        return np.stack(frames)

    def render_states(self, states: torch.Tensor | np.ndarray) -> np.ndarray:
        """Frames ``(T, H, W, 3)`` uint8 of simulator states ``(T, state_size)``."""
        return self._worker.submit(self._render, np.asarray(states, dtype=np.float64)).result()

    def frames(self, segment: TensorDictBase) -> np.ndarray:
        """Frames ``(T, H, W, 3)`` of one ``[T]`` segment (see :func:`physics_states`)."""
        return self.render_states(physics_states(self.env_id, segment))

    def write(self, segment: TensorDictBase, path: str | Path) -> Path:
        """Renders one ``[T]`` segment to the mp4 ``path``."""
        return write_mp4(path, self.frames(segment), fps=self.fps)

    def random_segments(self, n: int, length: int, seed: int = 0) -> list[np.ndarray]:
        """States ``(length, state_size)`` of ``n`` random-action stretches (practice clips)."""
        env = make_env(self.env_id, seed=seed)
        env.append_transform(RecordPhysicsState())
        out = [env.rollout(length, break_when_any_done=False).get(PHYSICS_KEY).numpy()
               for _ in range(n)]
        env.close()
        return out

    def close(self) -> None:
        """Frees the rendering env (on the thread that owns its EGL context); idempotent."""
        if self._closed:
            return
        self._closed = True

        def _close() -> None:
            if self._env is not None:
                self._env.close()
                self._env = None

        self._worker.submit(_close).result()
        self._worker.shutdown()
