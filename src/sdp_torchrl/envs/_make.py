"""``make_env``: one factory for every task of the paper."""

from __future__ import annotations

import os

# Headless rendering on CPU machines; osmesa and glfw fail where there is no display.
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torchrl.data import Binary, Unbounded  # noqa: E402
from torchrl.envs import (  # noqa: E402
    CatTensors,
    DMControlEnv,
    DoubleToFloat,
    EnvBase,
    GymWrapper,
    InitTracker,
    RewardSum,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.libs.gym import default_info_dict_reader  # noqa: E402

from sdp_torchrl.envs._tasks import TaskSpec, get_task  # noqa: E402


class _SuccessAsArray(gym.Wrapper):
    """Meta-World returns ``info["success"]`` as a Python float; TorchRL's info reader needs
    an array. Cast it to a boolean array so it becomes a ``success`` entry."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        info["success"] = np.asarray([bool(info.get("success", 0.0))])
        return obs, reward, terminated, truncated, info


# Both suites are CPU simulators: every env lives on the CPU, whatever device the networks
# train on. A declared device (rather than None) is what lets TorchRL's collectors and
# ``rollout(auto_cast_to_device=True)`` move data between the env and a GPU policy.
ENV_DEVICE = torch.device("cpu")


def _base_dmc(task: TaskSpec, seed: int, render_size: int) -> EnvBase:
    domain, name = task.native_name
    env = DMControlEnv(domain, name, from_pixels=False, device=ENV_DEVICE)
    env.set_seed(seed)
    return env


def _base_metaworld(task: TaskSpec, seed: int, render_size: int) -> EnvBase:
    import metaworld

    gym_env = metaworld.make_mt_envs(
        task.native_name,
        seed=seed,
        render_mode="rgb_array",
        width=render_size,
        height=render_size,
    )
    env = GymWrapper(_SuccessAsArray(gym_env), device=ENV_DEVICE)
    # Meta-World v3 declares the goal coordinates (the last 3 entries) with bounds [0, 0]
    # but fills them in, so the Box spec is wrong; declare the observation unbounded.
    obs_spec = env.observation_spec["observation"]
    new_spec = env.observation_spec.clone()
    new_spec["observation"] = Unbounded(shape=obs_spec.shape, dtype=obs_spec.dtype)
    env.observation_spec = new_spec
    env.set_info_dict_reader(
        default_info_dict_reader(["success"], spec={"success": Binary(n=1, shape=(1,), dtype=torch.bool)})
    )
    env.set_seed(seed)
    return env


def observation_keys(env: EnvBase) -> list[str]:
    """The base env's observation entries, in the order they are concatenated."""
    return [k for k in env.observation_spec.keys(True, True) if k != "success"]


def make_env(
    env_id: str,
    *,
    seed: int = 0,
    render_size: int = 84,
    reward_sum: bool = True,
) -> TransformedEnv:
    """Builds a TorchRL env for one of the paper's tasks.

    The env runs on the CPU (:data:`ENV_DEVICE`; both suites are CPU simulators) and yields
    a single float32 ``"observation"`` (the suite's observation entries
    concatenated), counts steps up to the suite's episode length (``"step_count"``,
    truncation at 1000 steps for DMControl, 500 for Meta-World), marks episode starts
    (``"is_init"``) and keeps the running true return (``"episode_reward"``). Meta-World envs
    also report ``"success"``. The true ``("next", "reward")`` is only for evaluation and
    scripted teachers; feedback runs train on ``("next", "learned_reward")``.

    Args:
        env_id: ``"dmc:<domain>-<task>"`` or ``"metaworld:<task>"``; see
            :data:`sdp_torchrl.envs.TASKS`.
        seed: seeds the simulator and the action spec.
        render_size: side in pixels of frames from :func:`render_frame` (Meta-World fixes
            it at construction; DMControl renders at any size).
        reward_sum: add a :class:`~torchrl.envs.RewardSum` for the episode return.

    Returns:
        A :class:`~torchrl.envs.TransformedEnv`; ``env.task`` holds its :class:`TaskSpec`.

    Raises:
        UnknownEnvError: for an id that is not one of the paper's tasks.

    Examples:
        >>> env = make_env("dmc:cartpole-swingup", seed=0)
        >>> env.observation_spec["observation"].shape
        torch.Size([5])
        >>> env.task.r_min
        0.0
    """
    task = get_task(env_id)
    builder = _base_dmc if task.suite.name == "dmc" else _base_metaworld
    base = builder(task, seed, render_size)
    obs_keys = observation_keys(base)
    env = TransformedEnv(base)
    # DMControl splits observations into named parts (position, velocity, ...); the
    # reward model and SAC both read one flat vector.
    if obs_keys != ["observation"]:
        env.append_transform(CatTensors(in_keys=obs_keys, out_key="observation", del_keys=True))
    env.append_transform(DoubleToFloat())
    # DMControl and Meta-World both truncate internally, but an explicit step counter keeps
    # the episode length visible in the data (and in the segment sampler).
    env.append_transform(StepCounter(max_steps=task.episode_length))
    env.append_transform(InitTracker())
    if reward_sum:
        env.append_transform(RewardSum())
    env.task = task
    env.render_size = render_size
    return env


def render_frame(env: EnvBase, size: int | None = None, camera_id: int = 0) -> np.ndarray:
    """Renders the env's current simulator state as an ``(H, W, 3)`` uint8 frame.

    Works headless with ``MUJOCO_GL=egl`` (set on import of :mod:`sdp_torchrl`).

    Args:
        env: an env from :func:`make_env`.
        size: frame side in pixels; defaults to the env's ``render_size``. Meta-World renders
            only at the size given to :func:`make_env`.
        camera_id: DMControl camera index (0 is the suite's tracking camera).
    """
    task: TaskSpec = env.task
    size = size or env.render_size
    base = env.base_env
    if task.suite.name == "dmc":
        return base._env.physics.render(height=size, width=size, camera_id=camera_id)
    frame = base._env.render()
    return np.ascontiguousarray(frame)
