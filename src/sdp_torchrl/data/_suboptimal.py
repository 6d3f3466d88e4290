"""Sub-optimal, reward-free transitions for SDP: collect, save, load, check, pseudo-label.

SDP (the paper's Algorithm 1) starts from transitions of a low-quality policy (a uniformly
random one by default), labels every one with the task's minimum reward ``r_min``, regresses
the reward model on them (phase 1) and prefills the agent's replay buffer with them
(phase 2). This module produces those transitions as a :class:`SuboptimalDataset`: a
TensorDict in TorchRL's transition layout, memory-mapped on disk, plus a ``metadata.json``
saying where it came from, so that a dataset is never silently used with the wrong env.

The ablation sources of the paper's appendix are here too: ``"fake"`` N(0, 1) inputs
(:func:`fake_transitions`, ``sec:fake_input_study``) and transitions of a fully trained policy
(``collect_suboptimal(..., policy=<checkpoint>, source="high-quality")``,
``sec:transition_quality``).
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType
from tqdm.auto import tqdm

from sdp_torchrl.data._policy import PolicyLike, _env_task, _resolve_policy
from sdp_torchrl.envs import ENV_DEVICE, get_task, make_env
from sdp_torchrl.training import make_collector
from sdp_torchrl.utils import package_version, resolve_device

__all__ = [
    "LEARNED_REWARD_KEY",
    "REQUIRED_KEYS",
    "TRAJ_KEY",
    "DatasetCorruptError",
    "DatasetMismatchError",
    "SuboptimalDataset",
    "as_env_batch",
    "check_compatible",
    "collect_suboptimal",
    "fake_transitions",
    "pseudo_label",
]

#: The field SACLoss reads (``set_keys(reward="learned_reward")``) and the reward model
#: regresses on in SDP phase 1; :func:`pseudo_label` writes ``r_min`` there.
LEARNED_REWARD_KEY: tuple[str, str] = ("next", "learned_reward")
#: Trajectory ids, as TorchRL's Collector writes them. Ids restart at 0 in every dataset and
#: every run, so code that mixes sources (the agent buffer) must offset them.
TRAJ_KEY: tuple[str, str] = ("collector", "traj_ids")
#: Entries every dataset must have to be used by SDP and the agent.
REQUIRED_KEYS: tuple[NestedKey, ...] = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
    ("next", "truncated"),
)
# Entries that reach the reward model and the critic as inputs; a NaN there poisons both.
_FINITE_KEYS: tuple[NestedKey, ...] = ("observation", "action", ("next", "observation"))
# RewardSum's running true return: dropped so that the true reward lives in exactly one
# field, ("next", "reward"), which the learner never reads. It is recomputable from it.
_DROPPED_ENV_KEYS = ("episode_reward",)

_FORMAT = "sdp_torchrl.suboptimal_dataset"
_FORMAT_VERSION = 1
_METADATA_FILE = "metadata.json"
_DATA_DIR = "data"
# Transitions per collector batch: large enough that per-batch overhead is negligible,
# small enough that a progress bar moves.
_FRAMES_PER_BATCH = 1000


class DatasetMismatchError(ValueError):
    """A dataset does not fit the env it is used with (keys, shapes, dtypes or robot)."""


class DatasetCorruptError(ValueError):
    """A saved dataset is incomplete or damaged (truncated file, bad metadata, NaN/inf)."""


def _key_name(key: NestedKey) -> str:
    return ".".join(key) if isinstance(key, tuple) else key


def _dtype_name(dtype: torch.dtype) -> str:
    return str(dtype).removeprefix("torch.")


def _dtype_from_name(name: str) -> torch.dtype:
    dtype = getattr(torch, name, None)
    if not isinstance(dtype, torch.dtype):
        raise ValueError(f"unknown dtype {name!r}")
    return dtype


def _describe_fields(data: TensorDictBase) -> dict[str, dict[str, Any]]:
    """Per-transition shape and dtype of every leaf, keyed by dotted name."""
    nb = data.batch_dims
    return {
        _key_name(key): {"shape": list(value.shape[nb:]), "dtype": _dtype_name(value.dtype)}
        for key, value in data.items(include_nested=True, leaves_only=True)
    }


def _check_finite(data: TensorDictBase, where: str) -> None:
    for key in _FINITE_KEYS:
        if key not in data.keys(include_nested=True):
            continue
        value = data.get(key)
        if not value.is_floating_point():
            continue
        bad = ~torch.isfinite(value)
        if bad.any():
            rows = bad.reshape(value.shape[0], -1).any(-1).nonzero().flatten()
            raise DatasetCorruptError(
                f"{where}: {_key_name(key)} holds NaN/inf in {rows.numel()} transition(s) "
                f"(first at index {rows[0].item()}). The reward model and critic cannot train "
                "on these; recollect the dataset, or drop those rows with "
                "data[torch.isfinite(...).all(-1)] before saving."
            )


@dataclass
class SuboptimalDataset:
    """Reward-free prior transitions for SDP, with where they came from.

    Attributes:
        data: a TensorDict of batch ``[N]`` in TorchRL's transition layout:
            ``observation``, ``action``, ``("next", "observation")``, ``("next", "reward")``
            (the TRUE reward, kept only for diagnostics such as the appendix's reward plot;
            the learner never reads it), ``("next", "done" | "terminated" | "truncated")``,
            ``("collector", "traj_ids")``, the step counters, and after
            :func:`pseudo_label` ``("next", "learned_reward")``. A loaded dataset's fields
            are memory-mapped read-write onto its files: call ``data.clone()`` for a
            private in-memory copy before writing into them.
        metadata: ``env_id``, ``robot``, ``suite``, ``source`` (``"random"``, a checkpoint
            path, ``"fake-normal"``, ``"high-quality: <ckpt>"``, ...), ``policy_checkpoint``,
            ``count``, ``seed``, ``r_min`` (``None`` until labelled), ``fields`` (shape and
            dtype per key), ``library_version``, ``created``.
        path: the folder it was saved to or loaded from, if any.
    """

    data: TensorDictBase
    metadata: dict[str, Any]
    path: Path | None = field(default=None)

    def __len__(self) -> int:
        return self.data.batch_size[0]

    @property
    def env_id(self) -> str | None:
        """The env the transitions were collected on (the SOURCE env in transfer runs)."""
        return self.metadata.get("env_id")

    @property
    def source(self) -> str:
        """What produced the transitions."""
        return self.metadata.get("source", "unknown")

    @property
    def r_min(self) -> float | None:
        """The pseudo-label, or ``None`` before :func:`pseudo_label`."""
        return self.metadata.get("r_min")

    def save(self, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
        """Writes the dataset as ``path/data`` (memory-mapped TensorDict) + ``path/metadata.json``.

        The folder is written under a temporary name and renamed into place, so an
        interrupted save never leaves a folder that looks complete.

        Args:
            path: the dataset folder.
            overwrite: replace an existing folder at ``path``.

        Returns:
            ``path``, which is also stored in :attr:`path`.

        Raises:
            FileExistsError: if ``path`` exists and ``overwrite`` is false.
            DatasetCorruptError: if observations or actions hold NaN/inf.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(
                f"{path} already exists; pass overwrite=True to replace it or pick another path."
            )
        _check_finite(self.data, "refusing to save the dataset")
        # Fields and count are re-read from the data: pseudo_label and user edits add keys.
        self.metadata["fields"] = _describe_fields(self.data)
        self.metadata["count"] = len(self)
        tmp = path.with_name(path.name + ".tmp")
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        # copy_existing: a loaded dataset's fields are already memmaps of other files.
        self.data.memmap(prefix=tmp / _DATA_DIR, copy_existing=True)
        (tmp / _METADATA_FILE).write_text(json.dumps(self.metadata, indent=2, sort_keys=True))
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
        self.path = path
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, env: EnvBase | None = None) -> SuboptimalDataset:
        """Loads a dataset written by :meth:`save`, checking it is whole and fits ``env``.

        Args:
            path: the dataset folder.
            env: the env the data will be used with; when given, :func:`check_compatible`
                runs against it.

        Returns:
            The dataset, its fields memory-mapped from disk.

        Raises:
            FileNotFoundError: if there is no folder at ``path``.
            DatasetCorruptError: missing or unreadable ``metadata.json``, a missing or
                truncated data file, or NaN/inf in observations or actions.
            DatasetMismatchError: if ``env`` is given and the data does not fit it.
        """
        path = Path(path)
        if not path.is_dir():
            raise FileNotFoundError(f"No dataset folder at {path}.")
        meta = _read_metadata(path)
        _check_files(path, meta)
        try:
            data = TensorDict.load_memmap(path / _DATA_DIR)
        except Exception as err:  # tensordict raises several types for damaged folders
            raise DatasetCorruptError(
                f"{path / _DATA_DIR} could not be read ({type(err).__name__}: {err}); "
                "the dataset is damaged, recollect it."
            ) from err
        if tuple(data.batch_size) != (meta["count"],) or _describe_fields(data) != meta["fields"]:
            raise DatasetCorruptError(
                f"{path}: the data ({data.batch_size[0] if data.batch_dims else 0} transitions, "
                f"fields {sorted(_describe_fields(data))}) does not match {_METADATA_FILE} "
                f"({meta['count']} transitions, fields {sorted(meta['fields'])}); one of them "
                "was changed after saving. Recollect the dataset."
            )
        _check_finite(data, f"dataset {path}")
        dataset = cls(data=data, metadata=meta, path=path)
        if env is not None:
            check_compatible(dataset, env)
        return dataset


def _read_metadata(path: Path) -> dict[str, Any]:
    meta_path = path / _METADATA_FILE
    if not meta_path.is_file():
        raise DatasetCorruptError(
            f"{meta_path} is missing: {path} is not a complete dataset (was a save "
            "interrupted?). Recollect it with collect_suboptimal(..., path=...)."
        )
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DatasetCorruptError(
            f"{meta_path} is not valid JSON ({err}); the file is corrupt. Restore it from a "
            "copy or recollect the dataset."
        ) from err
    missing = [k for k in ("format", "count", "fields") if not isinstance(meta, dict) or k not in meta]
    if missing:
        raise DatasetCorruptError(
            f"{meta_path} lacks {missing}; it was not written by SuboptimalDataset.save "
            "or was edited. Recollect the dataset."
        )
    if meta["format"] != _FORMAT:
        raise DatasetCorruptError(f"{meta_path} has format {meta['format']!r}, expected {_FORMAT!r}.")
    return meta


def _check_files(path: Path, meta: dict[str, Any]) -> None:
    """Compares every memmap file's size with what ``count`` transitions need.

    TensorDict.load_memmap maps a truncated file without complaint (the tail reads as
    garbage or faults later), so sizes are checked before loading.
    """
    count = int(meta["count"])
    for name, spec in meta["fields"].items():
        file = path / _DATA_DIR / Path(*name.split(".")).with_suffix(".memmap")
        if not file.is_file():
            raise DatasetCorruptError(
                f"{file} is missing: the dataset at {path} is incomplete. Recollect it."
            )
        try:
            dtype = _dtype_from_name(spec["dtype"])
        except (KeyError, ValueError) as err:
            raise DatasetCorruptError(f"{path / _METADATA_FILE}: bad dtype for {name}: {err}") from err
        itemsize = torch.empty((), dtype=dtype).element_size()
        expected = count * math.prod(spec["shape"]) * itemsize
        actual = file.stat().st_size
        if actual != expected:
            raise DatasetCorruptError(
                f"{file} holds {actual} bytes but {count} transitions of {name} "
                f"(shape {tuple(spec['shape'])}, {spec['dtype']}) need {expected}: the file is "
                "truncated or was overwritten (interrupted copy?). Recollect the dataset."
            )


def check_compatible(dataset: SuboptimalDataset, env: EnvBase) -> None:
    """Raises unless ``dataset`` can be used with ``env``.

    A dataset fits an env when it has every entry of :data:`REQUIRED_KEYS`, its observation
    and action shapes and dtypes equal the env's, and it was collected on the same robot.
    A different task of the same robot is accepted: that is the paper's transfer experiment
    (e.g. ``dmc:walker-stand`` data for ``dmc:walker-walk``). Envs without a ``task``
    attribute (not built by :func:`~sdp_torchrl.envs.make_env`) are checked by spaces only.

    Args:
        dataset: the prior data.
        env: the env it will be used with.

    Raises:
        DatasetMismatchError: naming every difference and how to fix it.
    """
    data = dataset.data
    src_id, src_robot = dataset.metadata.get("env_id"), dataset.metadata.get("robot")
    task = _env_task(env)
    dst_id = task.env_id if task is not None else type(env).__name__
    dst_robot = task.robot if task is not None else None

    problems: list[str] = []
    present = set(data.keys(include_nested=True, leaves_only=True))
    missing = [k for k in REQUIRED_KEYS if k not in present]
    if missing:
        problems.append(
            f"the dataset lacks {', '.join(_key_name(k) for k in missing)} (TorchRL layout "
            f"needs {', '.join(_key_name(k) for k in REQUIRED_KEYS)})"
        )
    nb = len(env.batch_size)
    obs_spec = env.observation_spec["observation"]
    specs = {"observation": obs_spec, "action": env.action_spec, ("next", "observation"): obs_spec}
    for key, spec in specs.items():
        if key not in present:
            continue
        value = data.get(key)
        got, want = tuple(value.shape[data.batch_dims:]), tuple(spec.shape[nb:])
        if got != want:
            problems.append(f"dataset {_key_name(key)} shape {got} != env {_key_name(key)} shape {want}")
        if value.dtype != spec.dtype:
            problems.append(
                f"dataset {_key_name(key)} dtype {_dtype_name(value.dtype)} != env "
                f"{_key_name(key)} dtype {_dtype_name(spec.dtype)} (cast it, e.g. "
                f"data.set({key!r}, data.get({key!r}).to(torch.{_dtype_name(spec.dtype)})), "
                "or recollect)"
            )
    robot_differs = src_robot is not None and dst_robot is not None and src_robot != dst_robot
    if not problems and not robot_differs:
        return
    where = f"the dataset was collected on {src_id} (robot {src_robot}) but the env is {dst_id}"
    if robot_differs:
        head = "; ".join(problems) if problems else "the robots differ"
        message = f"{head}: {where} (robot {dst_robot}); transfer needs the same robot"
    else:
        message = (
            f"{'; '.join(problems)}: {where}"
            + (f" (robot {dst_robot})" if dst_robot is not None else "")
            + f". Recollect with collect_suboptimal({dst_id!r}, ...)"
        )
    raise DatasetMismatchError(message)


# --------------------------------------------------------------------------- sources


def _base_metadata(env: EnvBase, *, source: str, seed: int, checkpoint: str | None) -> dict[str, Any]:
    task = _env_task(env)
    return {
        "format": _FORMAT,
        "format_version": _FORMAT_VERSION,
        "env_id": task.env_id if task is not None else None,
        "robot": task.robot if task is not None else None,
        "suite": task.suite.name if task is not None else None,
        "source": source,
        "policy_checkpoint": checkpoint,
        "seed": seed,
        "r_min": None,
        "pseudo_label_key": None,
        "traj_key": _key_name(TRAJ_KEY),
        "library_version": package_version(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def _transition_keys(env: EnvBase) -> list[NestedKey]:
    """The env-declared entries of a transition, at the root and under ``"next"``.

    Anything else a collector batch holds came from the policy (``loc``, ``scale``,
    log-probs) and is dropped: it describes the collecting policy, not the transition.
    """
    obs_done = [*env.full_observation_spec.keys(True, True), *env.full_done_spec.keys(True, True)]
    root = [*obs_done, *env.full_action_spec.keys(True, True)]
    nxt = [*obs_done, *env.full_reward_spec.keys(True, True)]
    keys: list[NestedKey] = [k for k in root if k not in _DROPPED_ENV_KEYS]
    keys += [("next", *(k if isinstance(k, tuple) else (k,))) for k in nxt if k not in _DROPPED_ENV_KEYS]
    return [*keys, TRAJ_KEY]


def collect_suboptimal(
    env_id_or_env: str | EnvBase,
    num_transitions: int,
    *,
    policy: PolicyLike | None = None,
    seed: int = 0,
    path: str | os.PathLike | None = None,
    source: str | None = None,
    progress: bool = True,
    device: str | torch.device | None = None,
) -> SuboptimalDataset:
    """Collects sub-optimal transitions with a TorchRL :class:`~torchrl.collectors.Collector`.

    SDP's prior data (paper Sec. 4, Algorithm 1): by default a policy uniform over the action
    spec (the paper's random policy). Episodes auto-reset at the suite's episode length;
    policies sample stochastically (the collector's default exploration).

    Sources, recorded in ``metadata["source"]``:

    - ``policy=None``: ``"random"``.
    - ``policy=<checkpoint from save_policy>``: the checkpoint path. A checkpoint of another
      task of the same robot is allowed; the dataset records the env it was collected on.
    - ``policy=<checkpoint>, source="high-quality"``: ``"high-quality: <path>"``, the
      appendix's transition-quality study (``sec:transition_quality``), where SDP is fed
      transitions of a fully trained policy and fails. It is collected exactly like any
      checkpoint source; only the label differs.
    - ``policy=<callable TensorDict policy>``: ``source`` or ``"callable: <type>"``.

    Args:
        env_id_or_env: an env id for :func:`~sdp_torchrl.envs.make_env` (built with ``seed``
            and closed afterwards), or an env, which is re-seeded with ``seed`` and left open.
        num_transitions: how many transitions to keep.
        policy: ``None`` (random), a checkpoint path, or a callable reading and writing a
            TensorDict.
        seed: seeds the env and, in a forked RNG that leaves the caller's untouched, the
            policy's sampling.
        path: if given, the dataset is saved there (see :meth:`SuboptimalDataset.save`).
        source: a label for the source (see above); defaults to a description of ``policy``.
        progress: show a tqdm progress bar.
        device: where the policy runs (a checkpoint is loaded there; a plain callable is
            handed CPU tensordicts, as it runs where the env does); None: torch's default device, the CPU unless set. The env steps on the CPU and the dataset is
            kept on the CPU either way, bound for disk.

    Returns:
        The dataset, unlabelled (``r_min`` is ``None``): call :func:`pseudo_label` next.

    Examples:
        >>> data = collect_suboptimal("dmc:cartpole-swingup", 200, progress=False)
        >>> data.data["observation"].shape, data.source
        (torch.Size([200, 5]), 'random')
    """
    if num_transitions < 1:
        raise ValueError(f"num_transitions must be positive, got {num_transitions}.")
    device = resolve_device(device)
    owns_env = isinstance(env_id_or_env, str)
    env = make_env(env_id_or_env, seed=seed) if owns_env else env_id_or_env
    if not owns_env:
        env.set_seed(seed)
    try:
        actor, description, checkpoint = _resolve_policy(policy, env, source, device)
        keys = _transition_keys(env)
        frames_per_batch = min(num_transitions, _FRAMES_PER_BATCH)
        batches, collected = [], 0
        # manual_seed reseeds every CUDA device too: fork them all, so the caller's GPU
        # streams are left untouched even when the policy runs on the CPU.
        forked = list(range(torch.cuda.device_count()))
        with torch.random.fork_rng(devices=forked):
            torch.manual_seed(seed)
            # total_frames=-1 and our own stop: a Collector that reaches total_frames closes
            # the env, which would close an env the caller passed in and still uses.
            collector = make_collector(
                env, actor, frames_per_batch=frames_per_batch, total_frames=-1, device=device,
                storing_device=ENV_DEVICE, exploration_type=ExplorationType.RANDOM,
            )
            try:
                desc = f"collect {getattr(_env_task(env), 'env_id', 'env')} ({description})"
                with tqdm(total=num_transitions, desc=desc, disable=not progress) as bar:
                    for batch in collector:
                        batches.append(batch.select(*keys, strict=False))
                        step = min(batch.numel(), num_transitions - collected)
                        collected += step
                        bar.update(step)
                        if collected >= num_transitions:
                            break
            finally:
                collector.shutdown(close_env=False)
        data = torch.cat(batches, 0)[:num_transitions].clone()
        meta = _base_metadata(env, source=description, seed=seed, checkpoint=checkpoint)
    finally:
        if owns_env:
            env.close()
    meta["num_trajectories"] = int(data.get(TRAJ_KEY).unique().numel())
    meta["count"] = num_transitions
    meta["fields"] = _describe_fields(data)
    _check_finite(data, f"collected from {meta['env_id']}")
    dataset = SuboptimalDataset(data=data, metadata=meta)
    if path is not None:
        dataset.save(path)
    return dataset


def fake_transitions(
    env: str | EnvBase,
    num_transitions: int,
    seed: int = 0,
    *,
    path: str | os.PathLike | None = None,
) -> SuboptimalDataset:
    """"Fake" transitions: observations and actions drawn i.i.d. from N(0, 1).

    The appendix's fake-input study (``sec:fake_input_study``) pre-trains the reward model
    on inputs of size dim(state) + dim(action) with every entry from N(0, 1), to test
    whether real transitions matter (they do). Only the reward-model phase uses them; the
    paper keeps true sub-optimal data for the agent's buffer. Actions are not clipped to the
    action bounds, as in the paper.

    The layout matches :func:`collect_suboptimal` so the same code reads both:
    ``("next", "observation")`` is an independent N(0, 1) draw; ``("next", "reward")`` is NaN
    because no env produced it (so any accidental use shows); every transition is its own
    one-step trajectory, marked truncated (not terminated) since no successor was simulated.

    Args:
        env: an env or env id; only its observation and action shapes and dtypes are used.
        num_transitions: how many transitions to draw.
        seed: seeds a private generator (the global RNG is untouched).
        path: if given, the dataset is saved there.

    Returns:
        The dataset, with ``metadata["source"] == "fake-normal"``.

    Examples:
        >>> fake = fake_transitions("dmc:cartpole-swingup", 100, seed=0)
        >>> fake.data["action"].shape, fake.source
        (torch.Size([100, 1]), 'fake-normal')
    """
    if num_transitions < 1:
        raise ValueError(f"num_transitions must be positive, got {num_transitions}.")
    owns_env = isinstance(env, str)
    env_obj = make_env(env, seed=seed) if owns_env else env
    try:
        nb = len(env_obj.batch_size)
        obs_spec = env_obj.observation_spec["observation"]
        act_spec = env_obj.action_spec
        n = num_transitions
        gen = torch.Generator().manual_seed(seed)

        def normal(spec) -> torch.Tensor:
            return torch.randn(n, *spec.shape[nb:], generator=gen).to(spec.dtype)

        flag = torch.zeros(n, 1, dtype=torch.bool)
        data = TensorDict(
            {
                "observation": normal(obs_spec),
                "action": normal(act_spec),
                "next": {
                    "observation": normal(obs_spec),
                    "reward": torch.full((n, 1), float("nan")),
                    "done": ~flag,
                    "terminated": flag.clone(),
                    "truncated": ~flag,
                },
                TRAJ_KEY: torch.arange(n),
            },
            batch_size=[n],
        )
        meta = _base_metadata(env_obj, source="fake-normal", seed=seed, checkpoint=None)
    finally:
        if owns_env:
            env_obj.close()
    meta["num_trajectories"] = n
    meta["count"] = n
    meta["fields"] = _describe_fields(data)
    dataset = SuboptimalDataset(data=data, metadata=meta)
    if path is not None:
        dataset.save(path)
    return dataset


# --------------------------------------------------------------------------- labels


def pseudo_label(
    data: SuboptimalDataset | TensorDictBase,
    r_min: float | None = None,
    *,
    key: NestedKey = LEARNED_REWARD_KEY,
) -> SuboptimalDataset | TensorDictBase:
    """SDP's pseudo-labelling: every transition's reward label becomes ``r_min``.

    The label goes into ``("next", "learned_reward")``, the one field that both consumers
    of the prior data read: the reward model regresses on it in SDP phase 1 (MSE to
    ``r_min``), and SACLoss reads it (``set_keys(reward="learned_reward")``) when the data
    prefills the agent's buffer in phase 2, where the reward model overwrites it after each
    update. The true ``("next", "reward")`` is left untouched for diagnostics, and ``r_min``
    is also recorded in the dataset's metadata so it survives that overwrite.

    The input is not modified: the result is a shallow copy (memory-mapped fields stay
    shared, nothing is written to disk) with one new, freshly allocated field, filled in one
    vectorised ``fill_``. It is a real tensor, not an expanded view, so it can be rewritten
    in place later.

    Args:
        data: a :class:`SuboptimalDataset` or a transition TensorDict of batch ``[N]``.
        r_min: the pseudo-label; the paper uses the task's minimum reward, 0 for every task
            (``env.task.r_min``). For a dataset it defaults to its source task's ``r_min``.
        key: where to write the label.

    Returns:
        The same type as ``data``, labelled.

    Examples:
        >>> ds = fake_transitions("dmc:cartpole-swingup", 10)
        >>> pseudo_label(ds, 0.0).data["next", "learned_reward"].unique()
        tensor([0.])
    """
    if isinstance(data, SuboptimalDataset):
        if r_min is None:
            if data.env_id is None:
                raise ValueError("r_min is required: the dataset records no env id to read it from.")
            r_min = get_task(data.env_id).r_min
        labelled = pseudo_label(data.data, r_min, key=key)
        meta = copy.deepcopy(data.metadata)
        meta["r_min"] = float(r_min)
        meta["pseudo_label_key"] = _key_name(key)
        meta["fields"] = _describe_fields(labelled)
        return SuboptimalDataset(data=labelled, metadata=meta, path=data.path)
    if r_min is None:
        raise ValueError("r_min is required when labelling a TensorDict (e.g. env.task.r_min).")
    if not math.isfinite(r_min):
        raise ValueError(f"r_min must be finite, got {r_min}.")
    reward_key = ("next", "reward")
    if reward_key in data.keys(include_nested=True):
        reward = data.get(reward_key)
        shape, dtype = reward.shape, reward.dtype if reward.is_floating_point() else torch.float32
    else:
        shape, dtype = (*data.batch_size, 1), torch.float32
    out = data.copy()
    out.set(key, torch.empty(shape, dtype=dtype).fill_(r_min))
    return out


def as_env_batch(dataset: SuboptimalDataset, env: EnvBase, learned_reward: float) -> TensorDict:
    """The dataset's transitions with exactly the fields a collector batch of ``env`` has,
    so that they share an agent buffer's storage with online data.

    Args:
        dataset: the transitions (e.g. another task's, for the transfer experiment).
        env: the env whose collector batches they stand beside (its ``fake_tensordict``
            gives the fields).
        learned_reward: the value of ``("next", "learned_reward")``: the pseudo-label
            ``r_min`` (relabelling overwrites it). Fields a dataset does not keep (the
            running ``episode_reward``, the ensemble std) start at 0.

    Examples:
        >>> env = make_env("dmc:cartpole-swingup")
        >>> data = collect_suboptimal(env, 20, progress=False)
        >>> as_env_batch(data, env, 0.0).batch_size
        torch.Size([20])
    """
    data = dataset.data
    n = data.batch_size[0]
    template = env.fake_tensordict()
    out = TensorDict({}, batch_size=[n])
    for key in template.keys(include_nested=True, leaves_only=True):
        spec_value = template.get(key)
        if key in data.keys(include_nested=True, leaves_only=True):
            out.set(key, data.get(key).clone())
        elif key == LEARNED_REWARD_KEY:
            out.set(key, torch.full((n, *spec_value.shape), learned_reward,
                                    dtype=spec_value.dtype))
        else:
            out.set(key, torch.zeros((n, *spec_value.shape), dtype=spec_value.dtype))
    out.set(TRAJ_KEY, data.get(TRAJ_KEY).clone())
    return out
