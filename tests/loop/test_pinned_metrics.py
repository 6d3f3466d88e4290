"""Behaviour pinned: two short fixed-seed runs reproduce their recorded metrics exactly.

The renovation of the trainer (issue "Renovation", point 7) must not change what a run
computes. Before it, a short SDP + PEBBLE run and a short R-PEBBLE run (cartpole-swingup,
3 000 env steps, one torch thread, tiny networks, the CPU) were recorded through the
pebble recipe; this test reruns the same configs and compares every logged row but the
timings (``time/`` keys and the wall-clock column): the same steps and keys in the same
order, each value within a relative 1e-4 of the recorded one (the CSV keeps 6 digits).

The fixtures' overrides set the run's length as ``fb.schedule.learning_steps=750`` (3 000 env
steps in all) since the recipes' top-level ``total_steps`` went; their rows were recorded
with ``total_steps=3000``, the same run, and were not re-recorded.

The tolerance is for the CPU, not for the code: the same torch build gives other last
digits on another CPU's kernels (an AMD AVX2 machine logged R-PEBBLE's final return as
0.349368 where the recording machine logged 0.34937), while a change of behaviour moves
these short runs' values far more. A mismatch after a deliberate change of behaviour is
refreshed with::

    .venv/bin/python -m tests.loop.test_pinned_metrics --record
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import pytest

from ..recipes.conftest import compose_config, load_recipe

FIXTURES = Path(__file__).resolve().parent / "fixtures"
# 2 000 random steps, 250 of exploration, SDP's 250 agent-update steps, then a feedback
# session every 250 steps; one evaluation episode at the end. Few SAC updates (about 1 000
# a run, the bulk of the time) keep the two runs within about half a minute.
COMMON = ["env_id=dmc:cartpole-swingup", "seed=0", "threads=1", "device=cpu",
          "fb.schedule.learning_steps=750",
          "fb.schedule.random_steps=2000", "fb.schedule.unsup_steps=250",
          "fb.schedule.agent_update_steps=250", "fb.schedule.feedback_frequency=250",
          "fb.queries.per_session=4", "fb.queries.budget=12", "fb.sdp.pretrain_max_epochs=2",
          "fb.reward_model.max_epochs=3", "fb.reward_model.hidden_sizes=[16,16]",
          "fb.reward_model.num_members=2", "fb.schedule.reset_updates=5",
          "sac.hidden_sizes=[16,16]", "sac.batch_size=16", "sac.frames_per_batch=250",
          "eval_every=3000", "eval_episodes=1", "wandb.mode=disabled", "progress=false",
          "plot=false",
          # Recorded before the cartpole preference preset standardised the reward's inputs:
          # raw inputs keep the recorded rows (the standardised path has its own tests).
          "fb.reward_model.input_standardization=none"]
RUNS = {
    "sdp_pebble": ["sdp=true", "feedback=preference"],
    "rpebble": ["sdp=false", "feedback=scalar"],
}


def logged_rows(run_dir: Path) -> list[list[str]]:
    """``metrics.csv``'s ``[step, key, value]`` rows in order, as written, without timings."""
    with open(run_dir / "metrics.csv", newline="") as f:
        return [[row["step"], row["key"], row["value"]] for row in csv.DictReader(f)
                if not row["key"].startswith("time/")]


def run_pinned(name: str, run_dir: Path) -> list[list[str]]:
    """Runs the pinned config ``name`` through the pebble recipe; returns its logged rows."""
    cfg = compose_config("pebble", [*COMMON, *RUNS[name], f"run_dir={run_dir}"])
    load_recipe("pebble").run(cfg)
    return logged_rows(run_dir)


@pytest.mark.parametrize("name", sorted(RUNS))
def test_a_short_run_reproduces_its_recorded_metrics(name, tmp_path):
    pinned = json.loads((FIXTURES / f"pinned_{name}.json").read_text())
    assert pinned["overrides"] == [*COMMON, *RUNS[name]], "the fixture is of another config"
    rows = run_pinned(name, tmp_path)
    for got, want in zip(rows, pinned["rows"], strict=False):  # the first difference, then the count
        assert got[:2] == want[:2] and same_value(got[2], want[2]), (
            f"first differing row: got {got}, recorded {want}")
    assert len(rows) == len(pinned["rows"])


def same_value(got: str, want: str) -> bool:
    """Two logged values agree: equal as written, or as floats within a relative 1e-4."""
    if got == want:
        return True
    try:
        return math.isclose(float(got), float(want), rel_tol=1e-4, abs_tol=1e-9)
    except ValueError:  # not numbers: only equality counts
        return False


def test_the_comparison_tolerates_cpu_digits_but_not_changes():
    assert same_value("0.349368", "0.34937") and same_value("48", "48")
    assert not same_value("0.3497", "0.34937") and not same_value("nan", "0.1")
    assert not same_value("49", "48") and not same_value("a", "b")


def record() -> None:
    """Re-records every fixture (only after a deliberate change of behaviour)."""
    import tempfile

    import torch

    torch.set_num_threads(1)
    FIXTURES.mkdir(exist_ok=True)
    for name in sorted(RUNS):
        with tempfile.TemporaryDirectory() as tmp:
            rows = run_pinned(name, Path(tmp))
        path = FIXTURES / f"pinned_{name}.json"
        path.write_text(json.dumps({"overrides": [*COMMON, *RUNS[name]], "rows": rows},
                                   indent=1) + "\n")
        print(f"wrote {path} ({len(rows)} rows)")


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python -m tests.loop.test_pinned_metrics --record")
    record()
