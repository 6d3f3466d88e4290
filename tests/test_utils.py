"""sdp_torchrl.utils: resolve_device (the one place that turns the recipes' ``device=``
into a torch device) and package_version (the one version source)."""

from __future__ import annotations

import re
from importlib import metadata
from pathlib import Path

import pytest
import torch

import sdp_torchrl
from sdp_torchrl.utils import dotted, package_version, resolve_device

from .conftest import requires_cuda


def test_cpu_and_none_are_the_cpu():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(torch.device("cpu")) == torch.device("cpu")
    assert resolve_device(None) == torch.device("cpu")


def test_none_follows_torchs_default_device():
    # A `with torch.device(...)` block around a build must be honoured, as torch does.
    with torch.device("meta"):
        assert resolve_device(None) == torch.device("meta")


def test_auto_takes_a_gpu_only_where_torch_sees_one(monkeypatch):
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == torch.device("cpu")
    assert resolve_device("AUTO") == torch.device("cpu")


@pytest.mark.parametrize("name", ["cuda", "cuda:0", "cuda:1"])
def test_cuda_without_a_gpu_fails_early_naming_the_fix(monkeypatch, name):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match=r"no CUDA device.*device=cpu.*device=auto"):
        resolve_device(name)


@pytest.mark.parametrize("name", ["meta", "mps", "tpu", "gpu", ""])
def test_other_devices_are_refused_with_the_choices(name):
    with pytest.raises(ValueError, match=r"auto.*cpu.*cuda"):
        resolve_device(name)


@requires_cuda
def test_cuda_comes_back_with_its_index():
    # The form parameters and TorchRL's collectors report: device comparisons must hold.
    assert resolve_device("cuda") == torch.device("cuda", torch.cuda.current_device())
    assert resolve_device("cuda") == torch.zeros(1, device="cuda").device
    with pytest.raises(ValueError, match="CUDA device"):
        resolve_device(f"cuda:{torch.cuda.device_count()}")


def test_the_version_is_written_only_in_pyproject():
    root = Path(__file__).resolve().parents[1]
    written = re.search(r'^version = "([^"]+)"$', (root / "pyproject.toml").read_text(), re.M)
    # A mismatch with pyproject.toml means a stale install: `pip install -e .` again.
    assert sdp_torchrl.__version__ == package_version() == metadata.version("sdp_torchrl") \
        == written.group(1)
    for path in (root / "src").rglob("*.py"):
        assert f'"{written.group(1)}"' not in path.read_text(), f"{path} writes the version"


def test_dotted_names_every_leaf_and_drops_empty_groups():
    assert dotted({"queries": {"budget": 10, "sampling": None}, "sac": {}, "seed": 0}) == \
        {"queries.budget": 10, "queries.sampling": None, "seed": 0}
