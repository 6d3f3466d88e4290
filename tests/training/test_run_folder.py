"""The run folder every recipe uses: finished runs are skipped, config.yaml is written first,
a finished twin is copied, and summary.json comes last."""

from __future__ import annotations

import json

import pytest
import yaml

from sdp_torchrl.training import RunFolder, RunLogger

CONFIG = {"env_id": "dmc:cartpole-swingup", "seed": 0, "run_dir": "x", "resolved_sac": {"tau": 0.01}}


def _finished_run(folder: RunFolder, score: float) -> str:
    text = folder.write_config(CONFIG)
    logger = RunLogger(folder.path, wandb_mode="disabled")
    logger.log({"eval/score": score}, 100)
    logger.close()
    folder.finish({"steps": 100, "final_score": score})
    return text


def test_a_folder_without_a_summary_is_not_finished(tmp_path, capsys):
    folder = RunFolder(tmp_path / "run", "sac")
    assert folder.finished() is None and not folder.path.exists()
    text = folder.write_config(CONFIG)
    assert yaml.safe_load((tmp_path / "run" / "config.yaml").read_text()) == CONFIG
    assert yaml.safe_load(text) == CONFIG
    assert folder.finished() is None  # a config alone is no finished run
    folder.finish({"steps": 3})
    assert folder.finished() == {"steps": 3}
    assert "already finished; nothing to do." in capsys.readouterr().out


def test_the_summary_is_written_after_the_plot(tmp_path):
    folder = RunFolder(tmp_path, "pebble")

    def plot(run_dir):
        assert not folder.summary_path.exists()  # the summary marks the run finished
        (run_dir / "curve.png").write_bytes(b"png")
        return run_dir / "curve.png"

    summary = folder.finish({"steps": 1}, plot=plot)
    assert summary["plot"] == str(tmp_path / "curve.png")
    assert json.loads(folder.summary_path.read_text()) == summary

    def broken(run_dir):
        raise RuntimeError("no display")

    other = RunFolder(tmp_path / "other", "pebble")
    other.path.mkdir()
    with pytest.raises(RuntimeError):
        other.finish({"steps": 1}, plot=broken)
    assert other.finished() is None


def test_a_finished_run_with_the_same_settings_is_copied(tmp_path, capsys):
    _finished_run(RunFolder(tmp_path / "grid_a" / "run", "pebble"), 7.0)
    folder = RunFolder(tmp_path / "grid_b" / "run", "pebble")
    text = folder.write_config({**CONFIG, "run_dir": "elsewhere"})  # the folder does not count
    assert folder.reuse(None, text) is None  # reuse=null: always train
    drawn = []

    def plot(run_dir):
        drawn.append(run_dir)
        return run_dir / "curve.png"

    copied = folder.reuse(str(tmp_path / "grid_a"), text, plot=plot)
    assert copied["final_score"] == 7.0 and copied["reused_from"] == str(tmp_path / "grid_a" / "run")
    assert "finished with the same settings" in capsys.readouterr().out
    # The source had no curve: the copy draws one and its summary names it.
    assert drawn == [folder.path] and copied["plot"] == str(folder.path / "curve.png")
    assert json.loads(folder.summary_path.read_text()) == copied
    other = RunFolder(tmp_path / "grid_b" / "seed1", "pebble")
    assert other.reuse(str(tmp_path), other.write_config({**CONFIG, "seed": 1})) is None


def test_reuse_must_name_a_folder(tmp_path):
    folder = RunFolder(tmp_path, "pebble")
    with pytest.raises(ValueError, match="reuse must be a folder"):
        folder.reuse(True, folder.write_config(CONFIG))


def test_a_folder_holding_a_run_with_other_settings_is_refused_naming_them(tmp_path, capsys):
    folder = RunFolder(tmp_path / "run", "pebble")
    folder.check_same_settings(CONFIG)  # nothing there yet: nothing to compare
    _finished_run(folder, 1.0)
    folder.check_same_settings({**CONFIG, "run_dir": "elsewhere"})  # not a setting
    changed = {**CONFIG, "resolved_sac": {"tau": 0.02}, "seed": 3}
    with pytest.raises(SystemExit) as err:
        folder.check_same_settings(changed)
    message = str(err.value)
    assert "holds a run with other settings" in message and str(folder.path) in message
    assert "resolved_sac.tau: 0.01 -> 0.02" in message and "seed: 0 -> 3" in message
    assert f"delete {folder.path}" in message
    folder.check_same_settings(changed, may_change=("resolved_sac.tau", "seed"))
    # A run's length, threads and device may change in every recipe, unasked.
    folder.check_same_settings({**CONFIG, "total_steps": 9, "threads": 2,
                                "resolved_device": "cuda",
                                "resolved_feedback": {"schedule": {"learning_steps": 5}}})
    # Other code resumes, with a warning that names both versions.
    (folder.path / "config.yaml").write_text(yaml.safe_dump({**CONFIG, "code_version": "tree-a"}))
    folder.check_same_settings({**CONFIG, "code_version": "tree-b"})
    assert "made by other code (tree-a; now tree-b)" in capsys.readouterr().out
    (folder.path / "config.yaml").write_text("[not, a, mapping")
    with pytest.raises(SystemExit, match="cannot be read"):
        folder.check_same_settings(CONFIG)
