"""One recipe run in its own process (sdp_torchrl.recipes.run_recipe_process), with a
stand-in script: the command, the result file, and a finished result that is not rerun."""

from __future__ import annotations

import json

import pytest

from sdp_torchrl.recipes import run_recipe_process

# Writes what a recipe leaves: metrics.csv (in target/ when asked), then summary.json.
FAKE_RECIPE = '''
import csv, json, sys
from pathlib import Path
args = dict(a.split("=", 1) for a in sys.argv[1:])
if args.get("fail"):
    sys.exit("failing as asked")
run_dir = Path(args["run_dir"])
metrics_dir = run_dir / "target" if args.get("target") else run_dir
metrics_dir.mkdir(parents=True, exist_ok=True)
with open(metrics_dir / "metrics.csv", "w", newline="") as f:
    rows = csv.writer(f)
    rows.writerow(["step", "key", "value", "wall_time"])
    for step, score in ((10, 1.0), (20, 3.0)):
        rows.writerow([step, "eval/score", score, 0.0])
(run_dir / "summary.json").write_text(json.dumps({"run_dir": str(run_dir), "seen": args}))
print("done")
'''


@pytest.fixture
def root(tmp_path):
    (tmp_path / "recipes").mkdir()
    (tmp_path / "recipes" / "fake.py").write_text(FAKE_RECIPE)
    return tmp_path


@pytest.mark.parametrize("target", [False, True])
def test_a_run_writes_its_result_once(root, target):
    run_dir, result = root / "runs" / "a" / "seed0", root / "results" / "a_seed0.json"
    overrides = ["seed=0", *(["target=1"] if target else [])]
    out = run_recipe_process(root / "recipes" / "fake.py", overrides, run_dir, result, root=root)
    # The command as a reader reruns it from the root; quiet, one thread, no wandb.
    assert out["command"] == ("python recipes/fake.py " + " ".join(overrides) +
                              " run_dir=runs/a/seed0 threads=1 progress=false wandb.mode=disabled")
    assert out["steps"] == [10, 20] and out["scores"] == [1.0, 3.0] and out["final_score"] == 3.0
    assert out["summary"]["run_dir"] == "runs/a/seed0"
    assert out["summary"]["seen"]["threads"] == "1"
    assert json.loads(result.read_text()) == out
    assert (root / "runs" / "a" / "seed0.log").read_text() == "done\n"
    # A result on disk is returned as it is: the run is not started again.
    (root / "recipes" / "fake.py").write_text("raise SystemExit(1)\n")
    assert run_recipe_process(root / "recipes" / "fake.py", overrides, run_dir, result,
                              root=root) == out


def test_a_failed_run_names_its_log(root):
    run_dir = root / "runs" / "b"
    with pytest.raises(RuntimeError, match=r"failed \(1\); see .*runs/b\.log"):
        run_recipe_process(root / "recipes" / "fake.py", ["fail=1"], run_dir,
                           root / "b.json", root=root)
    assert not (root / "b.json").exists()
    assert "failing as asked" in (root / "runs" / "b.log").read_text()
