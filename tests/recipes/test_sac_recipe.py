import inspect
import json
import re
from pathlib import Path

import pytest
import yaml

from sdp_torchrl.recipes import run_sac
from sdp_torchrl.training import read_metrics
from sdp_torchrl.utils import resolve_device

from ..conftest import requires_cuda
from .conftest import RECIPES, compose_config, load_recipe

TINY = ["sac.hidden_sizes=[32,32]", "sac.batch_size=32", "total_steps=300", "random_steps=100",
        "eval_every=200", "eval_episodes=1", "checkpoint_every=100", "log_every=100"]


@pytest.fixture(scope="module")
def sac():
    return load_recipe("sac")


def test_smoke_run_writes_csv_wandb_checkpoint_and_video(sac, tmp_path):
    cfg = compose_config("sac", [*TINY, f"run_dir={tmp_path}", "wandb.mode=offline",
                                 "video=true", "video_size=32", "video_frames=5"])
    summary = sac.run(cfg)
    assert summary["steps"] == 300
    metrics = read_metrics(tmp_path)
    steps, scores = metrics["eval/score"]
    assert list(steps) == [200, 300]
    assert "train/loss_qvalue" in metrics and "time/env_steps_per_s" in metrics
    assert (tmp_path / "checkpoint" / "state.pt").exists()
    assert list((tmp_path / "wandb").glob("offline-run-*"))
    assert list((tmp_path / "videos").glob("*.mp4"))
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["resolved_sac"]["batch_size"] == 32
    assert saved["device"] == "auto" and saved["resolved_device"] == str(resolve_device("auto"))
    assert json.loads((tmp_path / "summary.json").read_text())["final_score"] == pytest.approx(scores[-1], rel=1e-5)


def test_resume_continues_where_it_stopped(sac, tmp_path):
    first = compose_config("sac", [*TINY, "total_steps=200", f"run_dir={tmp_path}",
                                   "wandb.mode=disabled"])
    sac.run(first)
    import torch

    state = torch.load(tmp_path / "checkpoint" / "state.pt", weights_only=False)
    assert state["done_steps"] == 200
    updates_before = state["agent"]["num_updates"]
    (tmp_path / "summary.json").unlink()  # pretend the run was cut short at step 200
    second = compose_config("sac", [*TINY, "total_steps=400", f"run_dir={tmp_path}",
                                    "wandb.mode=disabled"])
    summary = sac.run(second)
    assert summary["steps"] == 400
    state = torch.load(tmp_path / "checkpoint" / "state.pt", weights_only=False)
    # 200 more env steps, all past the random phase: one update each.
    assert state["agent"]["num_updates"] == updates_before + 200
    steps, _ = read_metrics(tmp_path)["eval/score"]
    assert list(steps) == [200, 400]
    # A finished run is skipped when run again.
    assert sac.run(second)["steps"] == 400
    # The same folder with other settings is refused, naming them, and left as it was.
    other = compose_config("sac", [*TINY, "total_steps=400", "sac.batch_size=16",
                                   f"run_dir={tmp_path}", "wandb.mode=disabled"])
    with pytest.raises(SystemExit, match=r"resolved_sac.batch_size: 32 -> 16"):
        sac.run(other)
    assert sac.run(second)["steps"] == 400


def test_refuses_to_overwrite_without_resume(sac, tmp_path):
    cfg = compose_config("sac", [*TINY, "total_steps=100", f"run_dir={tmp_path}",
                                 "wandb.mode=disabled"])
    sac.run(cfg)
    cfg = compose_config("sac", [*TINY, "total_steps=200", f"run_dir={tmp_path}",
                                 "wandb.mode=disabled", "resume=false"])
    with pytest.raises(FileExistsError, match="resume=true"):
        sac.run(cfg)


def test_every_config_key_is_read_by_the_recipe():
    """A key in the YAML that the recipe never reads is a defect (STYLE.md, item 4)."""
    # recipes/sac.py runs sdp_torchrl.recipes.run_sac: its module reads the keys.
    source = inspect.getsource(inspect.getmodule(run_sac))
    config = yaml.safe_load((RECIPES / "configs" / "sac.yaml").read_text())
    for key, value in config.items():
        if key == "hydra":
            continue
        if isinstance(value, dict) and value and key != "sac":
            for sub in value:
                assert re.search(rf"cfg\.{key}\.{sub}\b", source), f"{key}.{sub} is never read"
        else:
            assert re.search(rf"cfg\.{key}\b", source), f"{key} is never read"


def test_unknown_env_id_fails_before_any_work(sac, tmp_path):
    from sdp_torchrl import UnknownEnvError

    cfg = compose_config("sac", [*TINY, "env_id=dmc:walker-run", f"run_dir={tmp_path}",
                                 "wandb.mode=disabled"])
    with pytest.raises(UnknownEnvError, match="Known ids"):
        sac.run(cfg)
    assert not Path(tmp_path, "metrics.csv").exists()


def test_cuda_without_a_gpu_fails_before_anything_is_written(sac, tmp_path, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    cfg = compose_config("sac", [*TINY, "device=cuda", f"run_dir={tmp_path / 'run'}",
                                 "wandb.mode=disabled"])
    with pytest.raises(ValueError, match=r"no CUDA device.*device=cpu"):
        sac.run(cfg)
    assert not (tmp_path / "run").exists()


@requires_cuda
def test_a_cuda_run_resumes_on_the_cpu(sac, tmp_path):
    import torch

    first = compose_config("sac", [*TINY, "total_steps=200", "device=cuda",
                                   f"run_dir={tmp_path}", "wandb.mode=disabled"])
    sac.run(first)
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["resolved_device"].startswith("cuda")
    state = torch.load(tmp_path / "checkpoint" / "state.pt", map_location="cpu", weights_only=False)
    (tmp_path / "summary.json").unlink()
    second = compose_config("sac", [*TINY, "total_steps=400", "device=cpu",
                                    f"run_dir={tmp_path}", "wandb.mode=disabled"])
    assert sac.run(second)["steps"] == 400
    after = torch.load(tmp_path / "checkpoint" / "state.pt", weights_only=False)
    assert after["agent"]["num_updates"] == state["agent"]["num_updates"] + 200
    assert after["agent"]["loss"]["log_alpha"].device.type == "cpu"


def test_the_oracle_takes_the_feedback_recipes_sac_network_and_loss_options():
    """sac.activation and sac.critic_loss reach the SAC settings, as in recipes/pebble.py."""
    from sdp_torchrl.agents import sac_preset
    from sdp_torchrl.recipes._config import set_fields

    cfg = compose_config("sac", [*TINY, "sac.activation=tanh", "sac.critic_loss=smooth_l1"])
    sac_cfg = sac_preset(cfg.env_id, cfg.experiment, cfg.scale).override(**set_fields(cfg.sac))
    assert (sac_cfg.activation, sac_cfg.critic_loss) == ("tanh", "smooth_l1")
    default = compose_config("sac", TINY)
    default_cfg = sac_preset(default.env_id, default.experiment, default.scale)
    assert default_cfg.override(**set_fields(default.sac)).activation == default_cfg.activation == "relu"
