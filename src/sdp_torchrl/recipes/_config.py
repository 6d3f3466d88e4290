"""What the recipes' Hydra configs need: the YAML's resolvers, composing a config in-process,
the overridden fields of a section, and the printed preset notes."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from sdp_torchrl.training import code_commit, code_version
from sdp_torchrl.utils import dotted


def slug(text: str) -> str:
    """A file-name-safe form of ``text``: ``"dmc:walker-walk"`` -> ``"dmc_walker-walk"``.

    Examples:
        >>> slug("dmc:walker-walk")
        'dmc_walker-walk'
    """
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text))


def sdp_name(sdp: bool) -> str:
    """``"sdp"`` or ``"base"``, for run folder names.

    Examples:
        >>> sdp_name(True), sdp_name(False)
        ('sdp', 'base')
    """
    return "sdp" if sdp else "base"


def register_resolvers() -> None:
    """Registers the OmegaConf resolvers the recipes' YAML uses (``${slug:...}``,
    ``${sdp_name:...}``); registering twice is harmless.

    Examples:
        >>> register_resolvers()
        >>> OmegaConf.create({"d": "${slug:dmc:cartpole-swingup}"}).d
        'dmc_cartpole-swingup'
    """
    if not OmegaConf.has_resolver("slug"):
        OmegaConf.register_new_resolver("slug", slug)
    if not OmegaConf.has_resolver("sdp_name"):
        OmegaConf.register_new_resolver("sdp_name", sdp_name)


def compose_config(config_dir: str | Path, name: str, overrides: list[str]) -> DictConfig:
    """A recipe's config as its command line would build it: ``name`` from ``config_dir``
    with the Hydra ``overrides``.

    Inside a running Hydra app (a recipe that runs other recipes, such as
    ``recipes/human_study.py``) the app's own config folder is searched instead, which must
    then be ``config_dir``.

    Args:
        config_dir: the recipes' config folder (``recipes/configs``).
        name: the config's name (``"pebble"``, ``"human"``, ...).
        overrides: Hydra overrides, as on the command line.

    Examples:
        >>> import sdp_torchrl, pathlib
        >>> configs = pathlib.Path(sdp_torchrl.__file__).parents[2] / "recipes" / "configs"
        >>> register_resolvers()
        >>> compose_config(configs, "sac", ["seed=3"]).seed
        3
    """
    if GlobalHydra.instance().is_initialized():
        return compose(name, overrides=overrides)
    with initialize_config_dir(str(Path(config_dir).resolve()), version_base="1.3"):
        return compose(name, overrides=overrides)


def set_fields(section: DictConfig) -> dict[str, Any]:
    """The fields a recipe's config section sets: its entries that are not ``None``, at
    every depth.

    The ``sac``, ``fb`` and ``prior_sac`` sections list every preset field a user may
    override as ``null``, so only the set ones replace a preset's value; ``fb`` is nested
    by group (``fb.schedule.random_steps``), and a group that sets nothing is left out;
    ``method_args`` starts empty and takes ``+key=value``.

    Args:
        section: the config section.

    Examples:
        >>> set_fields(OmegaConf.create({"queries": {"budget": 100, "sampling": None},
        ...                              "schedule": {"random_steps": None}}))
        {'queries': {'budget': 100}}
    """
    return _set_entries(OmegaConf.to_container(section))


def _set_entries(mapping: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict) and value:
            value = _set_entries(value) or None  # a group with nothing set: left out
        if value is not None:
            out[key] = value
    return out


def print_config_notes(tag: str, notes: tuple[str, ...], overridden: dict[str, Any]) -> None:
    """Prints a recipe's preset notes, then which preset values the command line replaced
    (a note describes its preset, so it names the preset's values, not the run's).

    Args:
        tag: the recipe's name, printed as ``[tag]``.
        notes: the presets' notes; empty ones are skipped.
        overridden: the command line's overrides of the presets' fields, by section
            (printed with dotted names, as on the command line).

    Examples:
        >>> print_config_notes("pebble", ("cpu scale", ""),
        ...                    {"sac": {}, "fb": {"queries": {"budget": 10}}})
        [pebble] cpu scale
        [pebble] overridden on the command line: fb.queries.budget=10
    """
    for note in notes:
        if note:
            print(f"[{tag}] {note}")
    if changed := dotted(overridden):
        print(f"[{tag}] overridden on the command line: "
              + ", ".join(f"{k}={v}" for k, v in changed.items()))


def resolved_config(cfg: DictConfig, device: Any, sac_cfg: Any, fb_cfg: Any = None,
                    method_cfg: Any = None) -> dict[str, Any]:
    """The mapping a run's ``config.yaml`` stores: ``cfg`` plus what it resolved to.

    Every recipe builds it here, so every run folder records the same things: the SAC
    config used (``resolved_sac``), the feedback config (``resolved_feedback``) and the
    method's (``resolved_method``) where the run has them, the device, and the code that
    ran (``code_version``: a finished run is reused only by the same code;
    ``code_commit``: where that code lies, to check out).

    Args:
        cfg: the run's composed Hydra config.
        device: the resolved device.
        sac_cfg: the :class:`~sdp_torchrl.agents.SACConfig` used.
        fb_cfg: the :class:`~sdp_torchrl.loop.FeedbackConfig` used, or None (SAC alone).
        method_cfg: the method's config dataclass, or None (PEBBLE, SAC alone).
    """
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["resolved_sac"] = {k: getattr(sac_cfg, k) for k in sac_cfg.__dataclass_fields__}
    if fb_cfg is not None:
        resolved["resolved_feedback"] = fb_cfg.to_dict()
    resolved["resolved_device"] = str(device)
    resolved["code_version"] = code_version()
    resolved["code_commit"] = code_commit()
    if method_cfg is not None:
        resolved["resolved_method"] = {k: getattr(method_cfg, k)
                                       for k in method_cfg.__dataclass_fields__}
    return resolved
