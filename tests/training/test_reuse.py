"""Reusing a finished run with the same settings: the key ignores exactly what does not
change the computation, only finished runs are found, and the copy reads as a run."""

from __future__ import annotations

import json

import pytest
import yaml

from sdp_torchrl.analysis import read_run
from sdp_torchrl.training import config_key, copy_finished_run, find_finished_run

BASE = {
    "env_id": "dmc:cartpole-swingup", "seed": 0, "method": "pebble", "feedback": "scalar",
    "sdp": True, "scale": "cpu", "threads": 1, "total_steps": None,
    "run_dir": "runs/a", "variant_name": "sdp", "progress": False, "plot": True,
    "wandb": {"mode": "offline", "project": "p"}, "reuse": "runs", "device": "auto",
    "fb": {"queries": {"budget": None}}, "sac": {"batch_size": None}, "method_args": {},
    "resolved_feedback": {"queries": {"budget": 1000},
                          "sdp": {"enabled": True, "pretrain_init": "pretrain"},
                          "note": "cpu scale: ..."},
    "resolved_sac": {"hidden_sizes": [256, 256], "batch_size": 128, "note": "cpu"},
    "resolved_device": "cpu", "code_version": "0123abcd",
}


def _key(**changes) -> str:
    config = json.loads(json.dumps(BASE))
    for dotted, value in changes.items():
        *parents, leaf = dotted.split("__")
        node = config
        for parent in parents:
            node = node[parent]
        node[leaf] = value
    return config_key(yaml.safe_dump(config))


@pytest.mark.parametrize("change", [
    {"run_dir": "runs/elsewhere"}, {"variant_name": "sdp_data50000"}, {"progress": True},
    {"plot": False}, {"wandb__mode": "disabled"}, {"reuse": None}, {"device": "cpu"},
    # The raw override of a value the preset already had: resolved_feedback is the same.
    {"fb__queries__budget": 1000}, {"resolved_feedback__note": "another wording"},
    {"high_quality_policy": "/policy.pt"},
    # The commit names where the code lies; code_version (below) is what it is.
    {"code_commit": "4567cdef"},
])
def test_the_key_ignores_what_does_not_change_the_run(change):
    assert _key(**change) == _key()


@pytest.mark.parametrize("change", [
    {"seed": 1}, {"sdp": False}, {"threads": 2}, {"total_steps": 80000},
    {"resolved_feedback__queries__budget": 200},
    {"resolved_feedback__sdp__pretrain_init": "zero"},
    {"resolved_sac__hidden_sizes": [256, 256, 256]}, {"resolved_device": "cuda:0"},
    {"prior_policy": "/policy.pt"}, {"code_version": "0123abcd+dirty"},
])
def test_the_key_changes_with_what_the_run_computes(change):
    assert _key(**change) != _key()


def test_the_key_rejects_a_config_that_is_not_a_mapping():
    with pytest.raises(ValueError, match="corrupt"):
        config_key("- a list\n")


def _run(folder, config: dict, *, finished: bool, score: float = 1.0):
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    (folder / "metrics.csv").write_text(
        f"step,key,value,wall_time\n10000,eval/score,{score},0\n20000,eval/score,{score + 1},0\n")
    if finished:
        (folder / "summary.json").write_text(json.dumps(
            {"final_score": score + 1, "steps": 20000, "run_dir": str(folder)}))
    return folder


def test_only_a_finished_run_with_the_same_key_is_found(tmp_path):
    key = config_key(yaml.safe_dump(BASE))
    _run(tmp_path / "grid_a" / "unfinished", BASE, finished=False)
    _run(tmp_path / "grid_a" / "other_seed", {**BASE, "seed": 1}, finished=True)
    (tmp_path / "grid_a" / "corrupt").mkdir()
    (tmp_path / "grid_a" / "corrupt" / "config.yaml").write_text("a: [unclosed\n")
    (tmp_path / "grid_a" / "corrupt" / "summary.json").write_text("{}")
    assert find_finished_run(tmp_path, key) is None
    same = _run(tmp_path / "grid_b" / "sdp", {**BASE, "run_dir": "elsewhere"}, finished=True)
    assert find_finished_run(tmp_path, key) == same
    assert find_finished_run(tmp_path, key, exclude=same) is None
    assert find_finished_run(tmp_path / "missing", key) is None


def test_a_copied_run_reads_as_its_own_arm_with_the_sources_scores(tmp_path):
    source = _run(tmp_path / "grid_a" / "sdp", BASE, finished=True, score=5.0)
    target = tmp_path / "grid_b" / "sdp_data50000"
    target.mkdir(parents=True)
    (target / "config.yaml").write_text(yaml.safe_dump(
        {**BASE, "variant_name": "sdp_data50000", "run_dir": str(target)}))
    summary = copy_finished_run(source, target)
    assert summary["run_dir"] == str(target) and summary["reused_from"] == str(source)
    assert json.loads((target / "summary.json").read_text()) == summary
    assert (target / "REUSED_FROM").read_text().strip() == str(source)
    record = read_run(target)
    assert record.variant == "sdp_data50000" and record.finished
    assert list(record.scores) == [5.0, 6.0]


def test_a_copy_of_a_copy_names_the_run_that_trained_and_warns_of_leftovers(tmp_path):
    source = _run(tmp_path / "a", BASE, finished=True)
    first = tmp_path / "b"
    first.mkdir()
    (first / "config.yaml").write_text(yaml.safe_dump(BASE))
    copy_finished_run(source, first)
    second = tmp_path / "c"
    (second / "checkpoint").mkdir(parents=True)  # an interrupted attempt of its own
    (second / "config.yaml").write_text(yaml.safe_dump(BASE))
    with pytest.warns(UserWarning, match="interrupted attempt"):
        summary = copy_finished_run(first, second)
    assert summary["reused_from"] == str(source)
    assert (second / "REUSED_FROM").read_text().strip() == str(source)
    assert (second / "checkpoint").is_dir()  # kept, never deleted


def _git_checkout(path, files):
    """A git repo at ``path`` with ``files`` ({relative path: text}) committed."""
    import subprocess

    for name, text in files.items():
        (path / name).parent.mkdir(parents=True, exist_ok=True)
        (path / name).write_text(text)
    git = ["git", "-C", str(path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git[:3], "init", "-q"], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", "c"], check=True)
    return git


def _versions_of(root, monkeypatch):
    """(code_version, code_commit) as they would read in a checkout at ``root``."""
    from sdp_torchrl.training import _reuse

    monkeypatch.setattr(_reuse, "_checkout_root", lambda: root)
    _reuse.code_version.cache_clear()
    _reuse.code_commit.cache_clear()
    try:
        return _reuse.code_version(), _reuse.code_commit()
    finally:
        _reuse.code_version.cache_clear()
        _reuse.code_commit.cache_clear()


def test_code_version_follows_src_and_recipes_and_code_commit_the_commit(tmp_path, monkeypatch):
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    git = _git_checkout(tmp_path, {"src/a.py": "x = 1\n", "recipes/r.py": "", "README.md": "a"})
    version, commit = _versions_of(tmp_path, monkeypatch)
    head = subprocess.run([*git[:3], "rev-parse", "HEAD"], capture_output=True, text=True)
    assert commit == head.stdout.strip()
    assert version.startswith("tree-") and len(version) == len("tree-") + 12
    # A commit outside src/ and recipes/ keeps the version and moves the commit.
    (tmp_path / "README.md").write_text("b")
    subprocess.run([*git, "commit", "-qam", "docs"], check=True)
    assert _versions_of(tmp_path, monkeypatch)[0] == version
    assert _versions_of(tmp_path, monkeypatch)[1] != commit
    # Uncommitted code is marked, and a commit of it is new code.
    (tmp_path / "recipes" / "r.py").write_text("y = 2\n")
    dirty_version, dirty_commit = _versions_of(tmp_path, monkeypatch)
    assert dirty_version == version + "+dirty" and dirty_commit.endswith("+dirty")
    subprocess.run([*git, "commit", "-qam", "code"], check=True)
    new_version = _versions_of(tmp_path, monkeypatch)[0]
    assert new_version != version and not new_version.endswith("+dirty")


def test_this_checkouts_code_commit_is_its_head():
    import subprocess
    from pathlib import Path

    from sdp_torchrl.training import code_commit, code_version

    root = Path(__file__).resolve().parents[2]
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                          text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout: code_version is the package version")
    assert code_commit().removesuffix("+dirty") == head.stdout.strip()
    assert code_version().startswith("tree-")
