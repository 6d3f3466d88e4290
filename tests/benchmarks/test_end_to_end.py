"""benchmarks/end_to_end.py compares finished runs at equal env steps, only while all ran."""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import end_to_end  # noqa: E402  (benchmarks/ is a folder of scripts)


def _write_run(folder: Path, start: float, eval_times: dict[int, float], steps: int = 30) -> None:
    """A run folder whose evaluation at each step came ``eval_times[step]`` s after start."""
    folder.mkdir()
    rows = ["step,key,value,wall_time"]
    rows += [f"{s},eval/score,1.0,{start + t}" for s, t in eval_times.items()]
    rows.append(f"10,time/agent_update,7.5,{start + 8.0}")
    (folder / "metrics.csv").write_text("\n".join(rows) + "\n")
    (folder / "summary.json").write_text(json.dumps(
        {"steps": steps, "wall_time_s": max(eval_times.values())}))


def test_times_ratios_and_the_overlap_step(tmp_path):
    # Random steps end at 10 s in both (evaluations 0 and 10 written together); "fast" ends
    # at 30 s, so "slow"'s step 30 (at 60 s) ran alone and is not compared.
    _write_run(tmp_path / "fast", 1000.0, {0: 10.0, 10: 10.0, 20: 20.0, 30: 30.0})
    _write_run(tmp_path / "slow", 1000.0, {0: 10.0, 10: 10.0, 20: 25.0, 30: 60.0})
    text = end_to_end.main([f"slow={tmp_path / 'slow'}", f"fast={tmp_path / 'fast'}",
                            "--command", "python recipes/pebble.py seed=0"])
    assert "| slow | 30 | 1.0 | nan | 7.5 |" in text
    assert "| fast | 30 | 0.5 | nan | 7.5 |" in text
    assert "**At the overlap step 20**" in text and "fast 0.80" in text
    assert "| 10 | 0.2 | 0.2 | 1.00 | yes |" in text
    assert "| 30 | 1.0 | 0.5 | 0.50 | no |" in text
    assert "| 0 |" not in text  # the random steps' evaluations collapse into their last
    assert "    python recipes/pebble.py seed=0" in text


def test_a_step_reached_before_every_run_had_started_is_not_compared(tmp_path):
    # "late" starts 15 s after "early": early's step 10 (at 10 s) ran before late began.
    _write_run(tmp_path / "early", 1000.0, {10: 10.0, 20: 30.0, 30: 50.0})
    _write_run(tmp_path / "late", 1015.0, {10: 10.0, 20: 25.0, 30: 40.0})
    text = end_to_end.main([f"early={tmp_path / 'early'}", f"late={tmp_path / 'late'}"])
    assert "| 10 | 0.2 | 0.2 | 1.00 | no |" in text
    assert "| 20 | 0.5 | 0.4 | 0.83 | yes |" in text and "**At the overlap step 20**" in text


def test_bad_folders_are_refused_by_name(tmp_path, capsys):
    with pytest.raises(SystemExit):
        end_to_end.main([f"a={tmp_path}"])
    assert "needs summary.json and metrics.csv" in capsys.readouterr().err
    _write_run(tmp_path / "run", 1000.0, {10: 10.0})
    (tmp_path / "run" / "metrics.csv").unlink()
    with pytest.raises(SystemExit):
        end_to_end.main([f"a={tmp_path / 'run'}"])
    assert "needs summary.json and metrics.csv" in capsys.readouterr().err
    _write_run(tmp_path / "ok", 1000.0, {10: 10.0})
    with pytest.raises(SystemExit):
        end_to_end.main([f"a={tmp_path / 'ok'}", f"a={tmp_path / 'ok'}"])
    assert "names two runs" in capsys.readouterr().err


def test_a_resumed_run_is_refused(tmp_path):
    _write_run(tmp_path / "resumed", 1000.0, {10: 10.0, 20: 20.0})
    with (tmp_path / "resumed" / "metrics.csv").open("a") as f:
        f.write("20,eval/score,1.0,1030.0\n")  # the same step again after a resume
    with pytest.raises(SystemExit, match="logged twice"):
        end_to_end.main([f"a={tmp_path / 'resumed'}"])
