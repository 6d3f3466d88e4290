"""Which trainer, method config and feedback-schedule changes each method name means."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

from sdp_torchrl.envs import get_task
from sdp_torchrl.loop import FeedbackConfig, HumanInTheLoopTrainer


@dataclass(frozen=True)
class MethodSpec:
    """One human-in-the-loop method as the recipes know it.

    Attributes:
        name: the recipe's ``method=`` value.
        title: the name in plots and tables (by feedback kind).
        feedback: the feedback kinds it supports.
        trainer: ``"module:Class"`` of its trainer, imported on first use.
        config: ``"module:Class"`` of its method config (None: it has none).
        preset: ``"module:function"`` ``(env_id, scale) -> config``; None: the config's
            defaults.
        fb_changes: FeedbackConfig fields the method sets,
            ``(fb_cfg, method_cfg) -> changes`` in :meth:`FeedbackConfig.override`'s form
            (``{"queries": {"segment_length": 60}}``).
    """

    name: str
    title: dict[str, str]
    feedback: tuple[str, ...]
    trainer: str
    config: str | None = None
    preset: str | None = None
    fb_changes: Callable[[FeedbackConfig, Any], dict[str, Any]] = field(
        default=lambda fb, method_cfg: {})


def _surf_changes(fb: FeedbackConfig, method_cfg: Any) -> dict[str, Any]:
    # tab:baseline_hyperparameters: segments stored at 60 steps, then cropped to [45, 55];
    # tab:reward_model_hyperparameters: 200 reward-model epochs in SURF runs.
    return {"queries": {"segment_length": 60}, "reward_model": {"max_epochs": 200}}


def _tamer_changes(fb: FeedbackConfig, method_cfg: Any) -> dict[str, Any]:
    from sdp_torchrl.methods._deep_tamer import deep_tamer_feedback
    changed = deep_tamer_feedback(fb, segment_size=method_cfg.segment_size)
    # The groups it changed, whole (override takes a group config in place of a mapping).
    return {f.name: getattr(changed, f.name) for f in fields(FeedbackConfig)
            if getattr(changed, f.name) != getattr(fb, f.name)}


_M = "sdp_torchrl.methods."
METHODS: dict[str, MethodSpec] = {spec.name: spec for spec in (
    MethodSpec("pebble", {"preference": "PEBBLE", "scalar": "R-PEBBLE"},
               ("preference", "scalar"), "sdp_torchrl.loop:HumanInTheLoopTrainer"),
    MethodSpec("rune", {"preference": "RUNE"}, ("preference",),
               _M + "_rune:RUNETrainer", _M + "_rune:RUNEConfig"),
    MethodSpec("surf", {"preference": "SURF"}, ("preference",),
               _M + "_surf:SURFTrainer", _M + "_surf:SURFConfig", fb_changes=_surf_changes),
    MethodSpec("mrn", {"preference": "MRN"}, ("preference",),
               _M + "_mrn:MRNTrainer", _M + "_mrn:MRNConfig", _M + "_mrn:mrn_preset"),
    MethodSpec("deep_tamer", {"scalar": "Deep TAMER"}, ("scalar",),
               _M + "_deep_tamer:DeepTAMERTrainer", _M + "_deep_tamer:DeepTAMERConfig",
               fb_changes=_tamer_changes),
)}


def _load(target: str):
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def get_method(name: str, feedback: str | None = None) -> MethodSpec:
    """The spec of ``name``; checks that it supports ``feedback``.

    Raises:
        ValueError: for an unknown method or an unsupported feedback kind, naming the
            choices.
    """
    if name not in METHODS:
        raise ValueError(f"Unknown method {name!r}; choose one of {sorted(METHODS)}.")
    spec = METHODS[name]
    if feedback is not None and feedback not in spec.feedback:
        raise ValueError(f"Method {name!r} takes {' or '.join(spec.feedback)} feedback, not "
                         f"{feedback!r}; set feedback={spec.feedback[0]}.")
    return spec


def method_title(name: str, feedback: str, sdp: bool) -> str:
    """E.g. ``"SDP + RUNE"``, ``"R-PEBBLE"``."""
    title = get_method(name, feedback).title[feedback]
    return f"SDP + {title}" if sdp else title


def method_feedback_config(name: str, fb_cfg: FeedbackConfig,
                           method_cfg: Any = None) -> FeedbackConfig:
    """``fb_cfg`` with the schedule changes the method makes (before user overrides).

    Args:
        name: the method.
        fb_cfg: the task's feedback preset.
        method_cfg: the method's config (:func:`method_config`); None: its defaults.
    """
    spec = get_method(name, fb_cfg.queries.kind)
    if method_cfg is None and spec.config is not None:
        method_cfg = _load(spec.config)()
    changes = spec.fb_changes(fb_cfg, method_cfg)
    return fb_cfg.override(**changes) if changes else fb_cfg


def method_config(name: str, env_id: str, scale: str, overrides: dict[str, Any] | None = None):
    """The method's own config: its preset for the task, then ``overrides``; None if the
    method has no config (PEBBLE, R-PEBBLE)."""
    spec = get_method(name)
    if spec.config is None:
        if overrides:
            raise ValueError(f"Method {name!r} has no method options; got {sorted(overrides)}.")
        return None
    get_task(env_id)  # unknown ids fail here, with the list of known ones
    cfg = _load(spec.preset)(env_id, scale) if spec.preset else _load(spec.config)()
    return cfg.override(**overrides) if overrides else cfg


def make_trainer(name: str, *args: Any, method_cfg: Any = None,
                 **kwargs: Any) -> HumanInTheLoopTrainer:
    """Builds the method's parts and trainer; arguments as
    :meth:`HumanInTheLoopTrainer.build`."""
    cls = _load(get_method(name).trainer)
    if method_cfg is None:
        return cls.build(*args, **kwargs)
    return cls.build(*args, method_cfg=method_cfg, **kwargs)
