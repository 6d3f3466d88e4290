"""Finished runs shared between experiment grids.

The ablation grids share arms: SDP + R-PEBBLE and R-PEBBLE at budget 1000 appear in six of
them, and in the data-amount grid at 50 000 random steps. Each grid keeps its own folder,
so that its report reads one folder, but a run whose settings match a finished run
elsewhere copies that run's results instead of training again.

Two runs match when their resolved configs (``config.yaml``) agree on everything that
decides what is computed. The folder, the arm's display name, progress bars, plots,
logging and the raw override sections do not count (the ``resolved_*`` sections hold the
values that were used). The code does count: the recipe stores :func:`code_version` (the
content of ``src/`` and ``recipes/``) in ``config.yaml``, so a run made by other code is
never copied, while a commit that changes only docs, results or experiment scripts keeps
the runs before it reusable. :func:`code_commit` (the commit itself, to check out) is stored
beside it and does not count. Files named by path (a ``prior_policy``, a
``teacher_checkpoint``) count by their path, not their content.
"""

from __future__ import annotations

import functools
import hashlib
import json
import shutil
import subprocess
import warnings
from pathlib import Path
from typing import Any

import yaml

from sdp_torchrl.utils import dotted, package_version, write_text_atomic

# Keys of a recipe's config.yaml that do not change what a run computes. fb, sac and
# method_args are the raw overrides: their effect is in resolved_feedback, resolved_sac
# and resolved_method. device is the request; resolved_device is what was used.
# code_commit names where the code lies; code_version is what the code is.
# variant_name and high_quality_policy are the ablation grids' own keys: a label, and a
# value that reaches the run only through prior_policy.
_NOT_COMPUTED = frozenset({"run_dir", "progress", "plot", "wandb", "reuse", "device", "fb",
                           "sac", "method_args", "variant_name", "high_quality_policy",
                           "code_commit"})
# The resolved sections' free-text note only describes the values beside it.
_NOTE = "note"
# What the analysis reads from a finished run, besides its config. The checkpoint (the
# whole replay buffer), the labels and the logs stay with the source, which REUSED_FROM
# names.
_COPIED = ("metrics.csv", "curve.png")


# What a run's code is: the package and the recipes with their Hydra configs. experiments/,
# benchmarks/, results/, docs and tests do not change what a run computes.
_CODE_PATHS = ("src", "recipes")


def _checkout_root() -> Path | None:
    """The git checkout whose ``src/`` holds this package, or ``None`` (an installed copy)."""
    package = Path(__file__).resolve().parents[1]
    root = package.parents[1]
    return root if package == root / "src" / "sdp_torchrl" else None


def _from_git(revisions: tuple[str, ...]) -> str | None:
    """``git rev-parse`` of ``revisions`` in this package's checkout, with ``+dirty`` when
    tracked files under the code paths differ from HEAD; ``None`` outside a git checkout
    (an installed copy: a git repo around it is not its source) or when git fails."""
    root = _checkout_root()
    if root is None:
        return None
    git = ["git", "-C", str(root)]
    try:
        parsed = subprocess.run([*git, "rev-parse", *revisions], capture_output=True,
                                text=True, timeout=10)
        if parsed.returncode != 0:
            return None
        dirty = subprocess.run([*git, "diff", "--quiet", "HEAD", "--", *_CODE_PATHS],
                               capture_output=True, timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return None
    return parsed.stdout.strip() + ("+dirty" if dirty else "")


@functools.cache
def code_version() -> str:
    """What code this process runs, for a run's ``config.yaml``: a hash of the git trees of
    ``src/`` and ``recipes/`` at HEAD (``tree-`` and 12 hex digits), with ``+dirty`` when
    tracked files there differ from HEAD; the package version outside a git checkout.

    Two commits that differ only outside those folders (docs, results, experiment scripts,
    tests) give the same version, so their runs stay reusable by each other.

    Examples:
        >>> code_version() != ""
        True
    """
    trees = _from_git(tuple(f"HEAD:{path}" for path in _CODE_PATHS))
    if trees is None:
        return package_version()
    parsed, dirty = trees.removesuffix("+dirty"), trees.endswith("+dirty")
    digest = hashlib.sha256(parsed.encode()).hexdigest()[:12]
    return f"tree-{digest}" + ("+dirty" if dirty else "")


@functools.cache
def code_commit() -> str:
    """The git commit this process runs from (``+dirty`` as in :func:`code_version`), for
    a run's ``config.yaml``: the checkout to make to rerun or resume it; the package
    version outside a git checkout.

    Examples:
        >>> code_commit() != ""
        True
    """
    return _from_git(("HEAD",)) or package_version()


def _computed(config: Any) -> dict[str, Any]:
    """The part of a parsed ``config.yaml`` that decides what a run computes."""
    if not isinstance(config, dict):
        raise ValueError("config.yaml does not hold a mapping; is the file corrupt?")
    return {k: ({kk: vv for kk, vv in v.items() if kk != _NOTE} if isinstance(v, dict) else v)
            for k, v in config.items() if k not in _NOT_COMPUTED}


def changed_settings(old_config: Any, new_config: Any, *,
                     may_change: tuple[str, ...] = ()) -> list[str]:
    """The settings two parsed ``config.yaml`` mappings disagree on, as ``key: old -> new``.

    Only what :func:`config_key` counts is compared, less ``code_version`` and the dotted
    keys in ``may_change`` (e.g. a run's length, which resuming may extend).

    Raises:
        ValueError: if either config is not a mapping (a corrupt file).
    """
    old, new = (dotted(_computed(c)) for c in (old_config, new_config))
    skip = {"code_version", *may_change}
    return [f"{key}: {old.get(key)!r} -> {new.get(key)!r}" for key in sorted(old.keys() | new.keys())
            if key not in skip and old.get(key) != new.get(key)]


def config_key(config_text: str) -> str:
    """A short hash of what a run computes, from its ``config.yaml`` text.

    Args:
        config_text: the run's resolved config as the recipe writes it.

    Returns:
        16 hex digits; equal for two configs that differ only in the keys that do not
        change the computation (folder, display name, logging, raw overrides).
    """
    blob = json.dumps(_computed(yaml.safe_load(config_text)), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def find_finished_run(root: str | Path, key: str, *, exclude: str | Path | None = None) -> Path | None:
    """A finished run folder under ``root`` whose config has ``key``, or ``None``.

    A run is finished when its ``summary.json`` exists; folders whose config cannot be read
    are skipped, never reused.

    Args:
        root: the folder searched, at any depth (e.g. ``runs/experiments``).
        key: :func:`config_key` of the run about to start.
        exclude: a folder never returned (the new run's own).
    """
    root = Path(root)
    if not root.is_dir():
        return None
    exclude = Path(exclude).resolve() if exclude is not None else None
    for summary in sorted(root.rglob("summary.json")):
        run_dir = summary.parent
        config = run_dir / "config.yaml"
        if run_dir.resolve() == exclude or not config.is_file():
            continue
        try:
            if config_key(config.read_text()) == key:
                return run_dir
        except (OSError, ValueError, TypeError, yaml.YAMLError):
            continue  # unreadable or corrupt: never reused
    return None


def copy_finished_run(source: str | Path, run_dir: str | Path) -> dict[str, Any]:
    """Copies a finished run's metrics and curve into ``run_dir``; returns its summary.

    ``run_dir`` must already hold its own ``config.yaml``. The summary written there names
    ``run_dir`` as the run's folder and the run that trained as ``reused_from`` (``source``,
    or the run ``source`` was itself copied from), and so does ``run_dir/REUSED_FROM``. A
    ``checkpoint/`` or ``feedback/`` left in ``run_dir`` by an interrupted attempt of its
    own is kept, with a warning.
    """
    source, run_dir = Path(source), Path(run_dir)
    summary = json.loads((source / "summary.json").read_text())
    origin = summary.get("reused_from", str(source))
    for name in _COPIED:
        if (source / name).is_file():
            shutil.copy2(source / name, run_dir / name)
    stale = [name for name in ("checkpoint", "feedback") if (run_dir / name).exists()]
    if stale:
        warnings.warn(f"{run_dir} keeps {', '.join(stale)} from an interrupted attempt of its "
                      f"own; its metrics are now those of {origin}.", stacklevel=2)
    summary.update(run_dir=str(run_dir), reused_from=origin)
    summary.pop("plot", None)
    if (run_dir / "curve.png").is_file():
        summary["plot"] = str(run_dir / "curve.png")
    (run_dir / "REUSED_FROM").write_text(f"{origin}\n")
    # Written last: summary.json marks the run finished.
    write_text_atomic(run_dir / "summary.json", json.dumps(summary, indent=2))
    return summary
