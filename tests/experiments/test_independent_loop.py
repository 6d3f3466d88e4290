"""The independent loop (TorchRL and torch only, the bisection's outside reference) runs
both arms and imports nothing of the library."""

import ast
import json
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "experiments" / "diagnostics" / "independent_loop.py"


def test_the_independent_loop_imports_nothing_of_the_library():
    tree = ast.parse(SCRIPT.read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not {m for m in modules if m and m.startswith("sdp_torchrl")}


@pytest.mark.parametrize("arm", ["sdp", "pebble"])
def test_a_tiny_independent_loop_spends_its_budget_and_writes_its_curve(arm, tmp_path):
    loop = runpy.run_path(str(SCRIPT), run_name="independent")
    out = tmp_path / "r.json"
    result = loop["run"](loop["parse_args"](["--tiny", "--arm", arm, "--out", str(out)]))
    assert result["labels"] == 4  # sessions after 1000 and 2000 learning steps, 2 queries each
    assert result["steps"] == [3000]  # one evaluation, on the env-step axis (1000 random)
    assert json.loads(out.read_text())["final"] == result["final"]
