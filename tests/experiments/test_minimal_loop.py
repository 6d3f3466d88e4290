"""The minimal loop of the library's pieces (the bisection's reference) runs both arms."""

import json
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("arm", ["sdp", "pebble"])
def test_a_tiny_minimal_loop_spends_its_budget_and_writes_its_curve(arm, tmp_path):
    loop = runpy.run_path(str(ROOT / "experiments" / "diagnostics" / "minimal_loop.py"), run_name="minimal")
    out = tmp_path / "r.json"
    result = loop["run"](loop["parse_args"](["--tiny", "--arm", arm, "--out", str(out)]))
    assert result["labels"] == 4  # 2 sessions of 2 queries
    # Evaluations every 200 of the 400 learning steps, on the env-step axis (300 random).
    assert result["steps"] == [500, 700]
    assert json.loads(out.read_text())["final"] == result["final"]
