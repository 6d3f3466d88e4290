"""Small helpers shared by the recipes."""

from __future__ import annotations

import re
from dataclasses import fields, replace
from typing import Any, TypeVar

from omegaconf import OmegaConf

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
