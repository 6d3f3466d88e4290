"""The throughput benchmark: its CleanRL-style anchor runs, and its ratios are the phase
timers divided by the right reference."""

import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(ROOT / "benchmarks"))  # as `python benchmarks/throughput.py` runs
    try:
        yield runpy.run_path(str(ROOT / "benchmarks" / "throughput.py"), run_name="throughput")
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


def test_the_cleanrl_anchor_steps_and_learns(bench):
    rates = bench["cleanrl_loop"]("dmc:cartpole-swingup", 60, 20, seed=0)
    assert rates["all"] > 0 and rates["learning"] > 0


def test_phase_ratios_divide_each_phase_by_its_reference(bench):
    run = {"steps": {"random": 1000, "unsup": 100, "agent_update": 200, "feedback_phase": 800},
           "timings": {"random": 2.0, "unsup": 4.0, "agent_update": 5.0, "first_session": 1.0,
                       "feedback_phase": 19.0, "feedback_sessions": 3.0, "checkpoint": 1.0}}
    ratios = bench["phase_ratios"](run, raw=1000.0, sac_loop=50.0)
    # By hand: 1000 / 2 / 1000; 100 / 4 / 50; 200 / 5 / 50; 800 / (19 + 1) / 50; (3 + 1) / 20.
    assert ratios == pytest.approx({"random": 0.5, "unsup": 0.5, "agent_update": 0.8,
                                    "feedback_phase": 0.8, "feedback_machinery_share": 0.2})
    baseline = {**run, "steps": {**run["steps"], "agent_update": 0}}
    assert "agent_update" not in bench["phase_ratios"](baseline, raw=1000.0, sac_loop=50.0)
