"""experiments/ covers the paper: every table and figure label is in experiments/README.md's
index, every config composes at both scales into presets a run can start from, and the
new grids sweep the paper's tasks. Nothing trains here."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from sdp_torchrl.agents import sac_preset
from sdp_torchrl.loop import feedback_preset
from sdp_torchrl.methods import method_config, method_feedback_config
from sdp_torchrl.recipes import set_fields

from ..loop.test_config import PAPER_DIR
from .test_ablations import _compose, _points

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "experiments" / "README.md"
EXPERIMENTS = sorted(p.stem for p in (ROOT / "experiments").glob("*.yaml"))
# Every \label{tab:...} and \label{fig:...} of the paper, in its order (the paper is not in
# the repository; test_the_labels_are_the_papers checks this list where it is on disk).
LABELS = (
    "fig:SDP_overview", "fig:preference_learning_exp", "fig:dm_control_scalar_fb",
    "fig:transfer_exp", "fig:human_study_result", "fig:sensitivity_ablation_plots",
    "tab:reward_model_hyperparameters", "tab:baseline_hyperparameters",
    "tab:SAC_hyperparams_same", "tab:SAC_env_specific_hyperparams", "tab:SAC_hyperparams_human",
    "fig:user_interface", "tab:hitl_survey", "tab:cs_vs_non_cs", "tab:AUC_demographics",
    "fig:changing_state_distr", "fig:true_reward_random_data",
    "fig:extra_method_ablation_and_fake_input_ablation_walker_walk", "fig:SDP_model_weights",
    "fig:method_ablation_cheetah_run", "fig:cheetah_run_fake_input_ablation",
    "fig:cheetah_run_phase_ablation", "fig:cheetah_run_prior_data_ablation",
    "fig:no_relabel_ablation", "fig:opt_SDP", "tab:scalar_feedback_dmc_final_performance",
    "tab:scalar_feedback_dmc_auc", "tab:preference_learning_dmcontrol_final_performance",
    "tab:preference_learning_dmcontrol_auc", "tab:preference_learning_metaworld_final_performance",
    "tab:preference_learning_metaworld_auc",
)
# The tasks of the paper's tables (sec:experiment_setup and the tables' rows).
DMC_PREFERENCE = {"dmc:walker-walk", "dmc:cheetah-run", "dmc:quadruped-walk",
                  "dmc:cartpole-swingup"}
METAWORLD = {"metaworld:hammer", "metaworld:door-unlock", "metaworld:door-lock",
             "metaworld:drawer-open", "metaworld:window-open"}
DMC_SCALAR = {"dmc:walker-walk", "dmc:cheetah-run", "dmc:quadruped-walk"}
METHODS = {"pebble", "rune", "surf", "mrn"}


def _index() -> dict[str, list[str]]:
    """The README's index table: label -> the cells after it."""
    rows = {}
    for line in README.read_text().split("## Index", 1)[1].split("\n## ", 1)[0].splitlines():
        match = re.match(r"\| `((?:tab|fig):[^`]+)` \|(.*)\|$", line)
        if match:
            rows[match.group(1)] = [c.strip() for c in match.group(2).split("|")]
    return rows


def test_the_index_lists_every_label_of_the_paper():
    index = _index()
    assert set(index) == set(LABELS)
    for label, (what, config, cpu) in index.items():
        assert what and cpu, label
        named = re.findall(r"`([\w./]+\.(?:yaml|py))", config)
        # A label is an experiment (a config or script that exists) or says why it is none.
        assert named or config.startswith("no experiment"), label
        for name in named:
            assert (ROOT / "experiments" / name).exists() or (ROOT / name).exists(), name


def test_every_experiment_config_is_in_the_readme():
    text = README.read_text()
    for name in EXPERIMENTS:
        assert f"`{name}.yaml`" in text and f"--config-name {name} -m" in text, name


@pytest.mark.skipif(not PAPER_DIR.is_dir(), reason="the paper's source is not on this machine")
def test_the_labels_are_the_papers():
    paper = "\n".join(p.read_text() for p in sorted(PAPER_DIR.glob("*.txt")))
    assert re.findall(r"\\label\{((?:tab|fig):[^}]+)\}", paper) == list(LABELS)


def _recipe(cfg) -> str:
    if "pair" in cfg:
        return "transfer"
    return "pebble" if "feedback" in cfg else "sac"


def _extra(name: str) -> list[str]:
    return ["high_quality_policy=/policy.pt"] if name == "ablation_high_quality" else []


def _build(cfg) -> None:
    """The presets the config's recipe builds before it trains (raises where one is missing)."""
    recipe = _recipe(cfg)
    if recipe == "sac":
        sac_preset(cfg.env_id, cfg.experiment, cfg.scale)
        return
    fb_over = set_fields(cfg.fb)
    if recipe == "transfer":
        pair = cfg.pairs[cfg.pair]
        sac_preset(pair.prior_env_id, "preference", cfg.scale)
        sac_preset(pair.target_env_id, "preference", cfg.scale)
        feedback_preset(pair.target_env_id, sdp=cfg.sdp, scale=cfg.scale, transfer=True).override(
            schedule={"random_steps": cfg.num_transitions}).override(**fb_over)
        return
    sac_preset(cfg.env_id, cfg.experiment, cfg.scale)
    fb = feedback_preset(cfg.env_id, cfg.feedback, sdp=cfg.sdp, scale=cfg.scale)
    args = {k: v for k, v in OmegaConf.to_container(cfg.method_args).items() if v is not None}
    method_cfg = method_config(cfg.method, cfg.env_id, cfg.scale, args)
    method_feedback_config(cfg.method, fb, method_cfg).override(**fb_over)


def _configs(name: str, scale: str = "paper"):
    """The config of every sweep point but the seed. Hydra composes the points that choose a
    config group (variant, task); plain values are merged into one composition, which is the
    same and keeps the test fast."""
    base = _compose(name, [*_extra(name), f"scale={scale}"])
    for point in _points(name):
        if any(p.split("=")[0] in ("variant", "task") for p in point):
            cfg = _compose(name, [*point, *_extra(name), f"scale={scale}"])
        else:
            cfg = OmegaConf.merge(base, OmegaConf.from_dotlist(point))
        HydraConfig.instance().set_config(cfg)  # for ${hydra:...} in run_dir
        yield cfg


@pytest.mark.parametrize("scale", ["paper", "cpu"])
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_sweep_point_composes_at_both_scales(name, scale):
    run_dirs = set()
    for cfg in _configs(name, scale):
        assert cfg.scale == scale and cfg.threads == 1
        _build(cfg)
        # experiments/report.py reads runs/experiments/<name>/<scale>.
        assert str(cfg.run_dir).startswith(f"runs/experiments/{name}/{scale}/")
        run_dirs.add(str(cfg.run_dir))
    assert len(run_dirs) == len(_points(name)), "two sweep points share a run folder"


def _swept(name: str, key: str) -> set:
    return {cfg[key] for cfg in _configs(name)}


def test_the_metaworld_grid_sweeps_the_papers_tasks_and_methods():
    params = _compose("preference_metaworld", []).hydra.sweeper.params
    assert _swept("preference_metaworld", "env_id") == METAWORLD
    assert set(params.method.split(",")) == METHODS
    assert set(params.sdp.split(",")) == {"true", "false"} and params.seed == "range(5)"
    assert _swept("preference_dmcontrol", "env_id") == DMC_PREFERENCE


def test_the_oracles_cover_the_tables_tasks():
    assert _swept("sac_oracle_preference", "env_id") == DMC_PREFERENCE | METAWORLD
    assert _swept("sac_oracle_scalar", "env_id") == DMC_SCALAR
    assert _compose("sac_oracle_scalar", []).experiment == "scalar"
    assert _compose("sac_oracle_preference", []).experiment == "preference"


def test_deep_tamer_runs_on_the_scalar_tables_tasks_with_the_oracle_grid_as_teacher():
    for scale in ("paper", "cpu"):
        oracles = {c.env_id: c.run_dir for c in _configs("sac_oracle_scalar", scale)}
        for cfg in _configs("scalar_dmcontrol_deep_tamer", scale):
            assert (cfg.method, cfg.feedback, cfg.sdp, cfg.seed) == ("deep_tamer", "scalar",
                                                                     False, 0)
            assert cfg.method_args.teacher_checkpoint == oracles[cfg.env_id]  # seed 0
    assert _swept("scalar_dmcontrol_deep_tamer", "env_id") == DMC_SCALAR
    assert DMC_SCALAR <= _swept("scalar_dmcontrol", "env_id")


def test_the_transfer_grid_runs_the_papers_pairs_and_three_arms():
    cfgs = list(_configs("transfer_exp"))
    pairs = {(c.pairs[c.pair].prior_env_id, c.pairs[c.pair].target_env_id) for c in cfgs}
    assert pairs == {("dmc:walker-stand", "dmc:walker-walk"),
                     ("dmc:quadruped-walk", "dmc:quadruped-run"),
                     ("metaworld:drawer-open", "metaworld:door-open")}
    arms = {(c.hydra.runtime.choices.variant, c.sdp, c.data) for c in cfgs}
    assert arms == {("baseline", False, "prior"), ("prior_task", True, "prior"),
                    ("target_task", True, "target")}
    assert {c.num_transitions for c in cfgs} == {50_000}  # sec:training_details


def test_the_appendix_figures_draw_the_papers_tasks():
    sys.path.insert(0, str(ROOT / "experiments"))
    import figures

    assert figures.PAPER_TASKS == {
        "dmc:walker-walk": "scalar",  # fig:SDP_model_weights: scalar feedback, Walker-walk
        "dmc:cheetah-run": "preference", "dmc:quadruped-walk": "preference",
        "metaworld:door-open": "preference",  # fig:changing_state_distr: Door open, preferences
    }
