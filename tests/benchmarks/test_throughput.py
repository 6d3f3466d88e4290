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


def test_the_end_to_end_rates_read_the_same_learning_steps_from_both_loops(bench, tmp_path):
    import json

    (tmp_path / "metrics.csv").write_text(
        "step,key,value,wall_time\n50000,eval/score,57,100.0\n60000,eval/score,80,225.0\n"
        "60000,feedback/labels,8,225.0\n70000,eval/score,90,350.0\n")
    assert bench["_library_rate"](tmp_path, 60_000, 70_000) == pytest.approx(80.0)  # 10k/125s
    (tmp_path / "ref.jsonl").write_text(json.dumps({"log": [
        {"pretrain_epochs": 1, "t": 5.0}, {"step": 10_000, "t": 200.0},
        {"step": 20_000, "t": 360.0}]}) + "\n")
    assert bench["_reference_rate"](tmp_path / "ref.jsonl", 10_000, 20_000) == pytest.approx(62.5)


def test_a_regenerated_report_keeps_its_hand_written_reading(bench, tmp_path):
    path = tmp_path / "throughput.md"
    bench["write_report"](path, "# Throughput\n\nold table\n")
    assert path.read_text() == "# Throughput\n\nold table\n"  # nothing to keep yet
    path.write_text(path.read_text() + "\n## Reading\n\n- what the numbers mean\n")
    text = bench["write_report"](path, "# Throughput\n\nnew table\n")
    assert text == path.read_text()
    assert text == "# Throughput\n\nnew table\n\n## Reading\n\n- what the numbers mean\n"
