"""The ablation grids: every sweep point builds a valid run in its own folder, the
high-quality-data option collects its policy's data once, and the figures script runs."""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf, open_dict

from sdp_torchrl.agents import SACConfig, make_actor
from sdp_torchrl.data import save_policy
from sdp_torchrl.envs import make_env
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods import method_config, method_feedback_config
from sdp_torchrl.recipes import (
    make_prior_data,
    register_resolvers,
    resolve_pebble_config,
    set_fields,
)
from sdp_torchrl.training import config_key

from ..recipes.conftest import compose_config

register_resolvers()
ROOT = Path(__file__).resolve().parents[2]
ABLATIONS = sorted(p.stem for p in (ROOT / "experiments").glob("ablation_*.yaml"))
SEARCH = f"hydra.searchpath=[file://{ROOT / 'recipes' / 'configs'}]"


def _compose(name: str, overrides: list[str]):
    with initialize_config_dir(config_dir=str(ROOT / "experiments"), version_base="1.3"):
        return compose(config_name=name, overrides=[SEARCH, *overrides],
                       return_hydra_config=True)


def _points(name: str) -> list[list[str]]:
    params = _compose(name, []).hydra.sweeper.params
    axes = [[f"{k}={v}" for v in str(values).split(",")]
            for k, values in params.items() if k != "seed"]
    return [list(p) for p in itertools.product(*axes)]


@pytest.mark.parametrize("name", ABLATIONS)
def test_every_sweep_point_builds_its_feedback_config_in_its_own_folder(name):
    run_dirs = set()
    for point in _points(name):
        extra = ["high_quality_policy=/policy.pt"] if name == "ablation_high_quality" else []
        cfg = _compose(name, [*point, *extra])
        HydraConfig.instance().set_config(cfg)
        fb = feedback_preset(cfg.env_id, cfg.feedback, sdp=cfg.sdp, scale=cfg.scale)
        fb = method_feedback_config(cfg.method, fb, method_config(cfg.method, cfg.env_id,
                                                                  cfg.scale, {}))
        fb = fb.override(**set_fields(cfg.fb))  # raises on a switch combination that is invalid
        variant = cfg.hydra.runtime.choices.get("variant")  # ablation_budget sweeps sdp itself
        if variant is not None:
            assert fb.sdp.enabled == (variant != "baseline")
            assert (cfg.prior_policy is not None) == (variant == "high_quality")
            assert fb.queries.budget == 1000
        run_dirs.add(str(cfg.run_dir))
    assert len(run_dirs) == len(_points(name)), "two sweep points share a run folder"


def test_the_ablations_use_the_papers_tasks():
    tasks = {name: {(c.env_id, c.feedback) for c in (_compose(name, p) for p in _points(name))}
             for name in ABLATIONS if name != "ablation_high_quality"}
    tasks["ablation_high_quality"] = {(c.env_id, c.feedback) for c in (
        _compose("ablation_high_quality", [*p, "high_quality_policy=/p.pt"])
        for p in _points("ablation_high_quality"))}
    walker, cheetah = ("dmc:walker-walk", "scalar"), ("dmc:cheetah-run", "preference")
    assert tasks["ablation_phases"] == tasks["ablation_data_amount"] == {walker, cheetah}
    assert tasks["ablation_no_relabel"] == tasks["ablation_zero_init"] == {walker}
    assert tasks["ablation_high_quality"] == {cheetah}
    assert tasks["ablation_yu2022"] == {("dmc:walker-walk", "preference")}


def test_prior_policy_data_is_collected_once_into_the_run_folder(tmp_path):
    env = make_env("dmc:cartpole-swingup")
    sac = SACConfig(hidden_sizes=(8,))
    policy = save_policy(tmp_path / "policy.pt", make_actor(sac, 5, env.action_spec),
                         "dmc:cartpole-swingup", sac)
    cfg = compose_config("pebble", [f"prior_policy={policy}", "progress=false"])
    first = make_prior_data(cfg, 40, tmp_path / "run")
    assert len(first) == 40 and first.source.startswith("high-quality")
    assert (tmp_path / "run" / "prior_data").exists()
    again = make_prior_data(cfg, 40, tmp_path / "run")
    assert torch.equal(again.data.get("action"), first.data.get("action"))
    assert make_prior_data(compose_config("pebble", []), 40, tmp_path / "x") is None


def test_figures_script_writes_the_three_figures(tmp_path):
    sys.path.insert(0, str(ROOT / "experiments"))
    import figures

    [summary] = figures.main(["--random-steps", "300", "--agent-update-steps", "50",
                              "--pretrain-epochs", "1", "--rollout-episodes", "1",
                              "--rollout-steps", "50", "--hidden", "8", "--out", str(tmp_path)])
    for path in summary["figures"]:
        assert Path(path).read_bytes()[:4] == b"\x89PNG"
    saved = json.loads((tmp_path / "dmc_cartpole-swingup" / "figures.json").read_text())
    assert saved["r_min"] == 0.0 and set(saved["weight_fraction_zero"]) == {"layers.0", "layers.1"}


def _cpu_key(name: str, *overrides: str) -> str:
    """config_key of one cpu-scale cartpole sweep point, as the recipe would store it."""
    cfg = _compose(name, ["scale=cpu", "task=cartpole_scalar", "seed=0", *overrides])
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]  # the recipe's cfg has no hydra node
    *_, resolved = resolve_pebble_config(cfg, torch.device("cpu"))
    assert resolved["reuse"] == "runs/experiments"
    return config_key(OmegaConf.to_yaml(resolved))


def test_the_arms_the_ablation_grids_share_have_one_key():
    hq = "high_quality_policy=/policy.pt"
    for variant in ("sdp", "baseline"):
        keys = {_cpu_key(name, f"variant={variant}") for name in
                ("ablation_phases", "ablation_zero_init", "ablation_fake_inputs",
                 "ablation_no_relabel", "ablation_yu2022")}
        keys.add(_cpu_key("ablation_high_quality", f"variant={variant}", hq))
        keys.add(_cpu_key("ablation_data_amount", f"variant={variant}",
                          "fb.schedule.random_steps=50000"))
        assert len(keys) == 1, variant
    # ... and every ablation arm differs from them and from each other.
    own = [_cpu_key("ablation_phases", "variant=sdp"), _cpu_key("ablation_phases", "variant=baseline"),
           _cpu_key("ablation_phases", "variant=pretrain_only"),
           _cpu_key("ablation_zero_init", "variant=zero_init"),
           _cpu_key("ablation_high_quality", "variant=high_quality", hq),
           _cpu_key("ablation_data_amount", "variant=sdp", "fb.schedule.random_steps=5000"),
           _cpu_key("ablation_phases", "variant=sdp", "seed=1")]
    assert len(set(own)) == len(own)
