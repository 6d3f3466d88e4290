"""Small helpers the library's own modules share: frozen-config overrides, the device, atomic
writes, the package version."""

from __future__ import annotations

from dataclasses import fields, replace
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

import torch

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
    changed = replace(config, **fixed)
    template = getattr(config, _NOTE_TEMPLATE, None)
    # A preset's note states the preset's numbers; written again from the changed fields, it
    # states the run's (a note given in ``changes`` replaces the template).
    return with_note(changed, template) if template and "note" not in changes else changed


_NOTE_TEMPLATE = "_note_template"


def with_note(config: T, template: str) -> T:
    """A copy of a config with its ``note`` written from ``template`` by its own fields.

    ``template`` is a :meth:`str.format` string over ``config.note_values()`` (its fields by
    name, and values derived from them); :func:`override_fields` writes the note again after
    every change, so the numbers a note states are always those of the fields beside it.

    Args:
        config: a frozen config dataclass with a ``note`` field and a ``note_values()``
            method.
        template: the note, with ``{field}`` where it states a field's value.
    """
    out = replace(config, note=template.format_map(config.note_values()))
    object.__setattr__(out, _NOTE_TEMPLATE, template)  # not a field: never compared or stored
    return out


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


def package_version() -> str:
    """The installed package's version, from its metadata (``pyproject.toml`` is the one place
    it is written); ``"unknown"`` for a source tree that was never installed.

    Examples:
        >>> package_version() != ""
        True
    """
    try:
        return metadata.version("sdp_torchrl")
    except metadata.PackageNotFoundError:
        return "unknown"


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` through a temporary file and a rename, so that a reader
    (another grid looking for finished runs) never sees a half-written file."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    partial.write_text(text)
    partial.replace(path)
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


def dotted(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping's leaves by dotted key: ``{"queries": {"budget": 10}, "sac": {}}``
    as ``{"queries.budget": 10}``."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(dotted(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
