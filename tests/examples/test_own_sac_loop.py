"""Smoke run of examples/own_sac_loop.py exactly as a user runs it (a subprocess)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(120)
def test_own_sac_loop_runs_on_a_tiny_budget():
    proc = subprocess.run(
        [sys.executable, "examples/own_sac_loop.py", "--tiny", "--threads", "1"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("pre-trained r̂ on 500 random transitions")
    assert [line for line in lines if line.startswith("round ")][-1].startswith(
        "round 2 @ step 300: 16 labels")
    assert lines[-1].startswith("final: eval/return=")
    assert lines[-1].endswith("over 1 episodes, 16 preference labels")
