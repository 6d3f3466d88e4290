"""Small helpers shared by the recipes."""

from __future__ import annotations

import functools
import re
import subprocess
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, TypeVar

import torch
from omegaconf import DictConfig, OmegaConf

T = TypeVar("T")


def override_fields(config: T, what: str, changes: dict[str, Any]) -> T:
    """A copy of a frozen config dataclass with some fields changed.

    Unknown names raise a ValueError that lists the known ones; lists (from YAML) become
    tuples, the type of every sequence field of the library's configs.
    """
    known = {f.name for f in fields(config)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ValueError(f"Unknown {what} field(s) {unknown}. Known fields: {sorted(known)}")
    fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in changes.items()}
    return replace(config, **fixed)


DEVICE_CHOICES = ("auto", "cpu", "cuda", "cuda:<index>")


def resolve_device(device: str | torch.device | None = "auto") -> torch.device:
    """The torch device a run trains on, from the recipes' ``device=`` value.

    ``"auto"`` is the first CUDA device when torch sees one, else the CPU; ``None`` is the
    CPU (torch's own default for modules and tensors). CUDA devices come back with their
    index (``cuda`` -> ``cuda:0``), the form parameters and TorchRL's collectors report, so
    device comparisons hold. Asking for CUDA where torch sees none fails here, before
    anything is built, rather than deep inside the first forward pass.

    Args:
        device: ``"auto"``, ``"cpu"``, ``"cuda"``, ``"cuda:<index>"``, a ``torch.device``,
            or None.

    Returns:
        The resolved device.

    Raises:
        ValueError: for a CUDA device torch cannot see (the message names the fix:
            ``device=cpu`` or ``device=auto``), or for another device type.

    Examples:
        >>> resolve_device("cpu")
        device(type='cpu')
        >>> resolve_device("auto").type in ("cpu", "cuda")
        True
    """
    if device is None:
        # torch's own default, so a ``with torch.device(...)`` block around a build is kept.
        return torch.get_default_device()
    if isinstance(device, str) and device.strip().lower() == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError) as err:
        raise ValueError(f"Unknown device {device!r}; choose one of {list(DEVICE_CHOICES)}.") from err
    if device.type == "cpu":
        return torch.device("cpu")
    if device.type != "cuda":
        # Other accelerators (mps, xpu, ...) are untested with this library's fused Adam
        # and collectors; refuse them rather than fail half-way through a run.
        raise ValueError(f"Device {str(device)!r} is not supported; choose one of "
                         f"{list(DEVICE_CHOICES)}.")
    if not torch.cuda.is_available():
        raise ValueError(
            f"device={str(device)!r} was asked for, but torch sees no CUDA device (torch "
            f"{torch.__version__}, CUDA build: {torch.version.cuda or 'none'}). Run with "
            "device=cpu, or device=auto to take a GPU only where there is one; for a GPU, "
            "install a CUDA build of torch (CONTRIBUTING.md, Set up).")
    index = torch.cuda.current_device() if device.index is None else device.index
    if index >= torch.cuda.device_count():
        raise ValueError(f"device={str(device)!r} was asked for, but torch sees "
                         f"{torch.cuda.device_count()} CUDA device(s); use device=cuda:0 .. "
                         f"cuda:{torch.cuda.device_count() - 1}, device=cpu or device=auto.")
    return torch.device("cuda", index)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` through a temporary file and a rename, so that a reader
    (another grid looking for finished runs) never sees a half-written file."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    partial.write_text(text)
    partial.replace(path)
    return path


@functools.cache
def code_version() -> str:
    """The code this process runs, for a run's ``config.yaml``: the git commit of the
    checkout the package lies in, with ``+dirty`` when tracked files under ``src/`` or
    ``recipes/`` differ from it; the package version outside a git checkout."""
    from sdp_torchrl import __version__

    here = Path(__file__).resolve().parent
    root = here.parents[1]
    if here != root / "src" / "sdp_torchrl":
        return __version__  # an installed copy: a git repo around it is not its source
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD", "--", "src",
                                "recipes"], capture_output=True, timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return __version__
    return commit + ("+dirty" if dirty else "")


def slug(text: str) -> str:
    """A file-name-safe form of ``text``: ``"dmc:walker-walk"`` -> ``"dmc_walker-walk"``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text))


def register_resolvers() -> None:
    """Registers the OmegaConf resolvers the recipes' YAML uses (``${slug:...}``, ``${sdp_name:...}``)."""
    if not OmegaConf.has_resolver("slug"):
        OmegaConf.register_new_resolver("slug", slug)
    if not OmegaConf.has_resolver("sdp_name"):
        OmegaConf.register_new_resolver("sdp_name", sdp_name)


def sdp_name(sdp: bool) -> str:
    """``"sdp"`` or ``"base"``, for run folder names."""
    return "sdp" if sdp else "base"


def set_fields(section: DictConfig) -> dict[str, Any]:
    """The fields a recipe's config section sets: its entries that are not ``None``.

    The ``sac``, ``fb`` and ``prior_sac`` sections list every preset field a user may
    override as ``null``, so only the set ones replace a preset's value; ``method_args``
    starts empty and takes ``+key=value``.
    """
    return {k: v for k, v in OmegaConf.to_container(section).items() if v is not None}


def print_config_notes(tag: str, notes: tuple[str, ...], overridden: dict[str, Any]) -> None:
    """Prints a recipe's preset notes, then which preset values the command line replaced
    (a note describes its preset, so it names the preset's values, not the run's).

    Args:
        tag: the recipe's name, printed as ``[tag]``.
        notes: the presets' notes; empty ones are skipped.
        overridden: the command line's overrides of the presets' fields.
    """
    for note in notes:
        if note:
            print(f"[{tag}] {note}")
    if overridden:
        print(f"[{tag}] overridden on the command line: "
              + ", ".join(f"{k}={v}" for k, v in overridden.items()))


def plot_curve(run_dir, title: str, key: str = "eval/score"):
    """Plots a run's evaluation curve from its ``metrics.csv`` to ``run_dir/curve.png``."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sdp_torchrl.training import read_metrics

    metrics = read_metrics(run_dir)
    fig, ax = plt.subplots(figsize=(6, 4))
    if key in metrics:
        steps, values = metrics[key]
        ax.plot(steps, values, marker="o")
    if "feedback/labels" in metrics:
        twin = ax.twinx()
        steps, labels = metrics["feedback/labels"]
        twin.step(steps, labels, where="post", color="gray", alpha=0.5)
        twin.set_ylabel("labels used", color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel(key)
    ax.set_title(title)
    fig.tight_layout()
    path = Path(run_dir) / "curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def module_device(module: object) -> torch.device | None:
    """The device of ``module``'s first parameter; None for anything without parameters.

    Examples:
        >>> module_device(torch.nn.Linear(2, 1))
        device(type='cpu')
        >>> module_device(len) is None
        True
    """
    parameters = getattr(module, "parameters", None)
    first = next(iter(parameters()), None) if callable(parameters) else None
    return None if first is None else first.device
