"""Shared test setup: one torch thread (tests are small; two threads only add contention)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_SILENT", "true")

import torch  # noqa: E402

torch.set_num_threads(1)

import pytest  # noqa: E402

# CUDA cases run only where torch sees a GPU; elsewhere they show up as skipped, so a CPU-only
# run says what it did not check.
requires_cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


@pytest.fixture(params=["cpu", pytest.param("cuda", marks=requires_cuda)])
def device(request) -> torch.device:
    """Each device this machine can train on: the CPU, and the first GPU where there is one."""
    from sdp_torchrl.utils import resolve_device

    return resolve_device(request.param)
