import json
import re
import shutil

import pytest
import yaml

from sdp_torchrl.data import SuboptimalDataset, load_policy
from sdp_torchrl.envs import make_env
from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.training import read_metrics

from .conftest import RECIPES, assert_fields_of, compose_config, load_recipe

TINY = ["pair=walker", "pairs.walker.prior_steps=300", "pairs.walker.prior_random_steps=100",
        "num_transitions=300", "fb.schedule.learning_steps=500", "fb.queries.budget=4",
        "fb.schedule.feedback_frequency=200", "fb.queries.per_session=2",
        "fb.schedule.unsup_steps=100", "fb.reward_model.max_epochs=2",
        "fb.reward_model.hidden_sizes=[16,16]", "fb.sdp.pretrain_max_epochs=2",
        "fb.schedule.agent_update_steps=100", "fb.schedule.reset_updates=2",
        "sac.hidden_sizes=[16,16]", "sac.batch_size=16", "prior_sac.hidden_sizes=[16,16]",
        "prior_sac.batch_size=16", "eval_every=900", "eval_episodes=1", "wandb.mode=disabled",
        "progress=false"]


def test_smoke_run_trains_the_prior_policy_collects_and_transfers(tmp_path):
    transfer = load_recipe("transfer")
    cfg = compose_config("transfer", [*TINY, f"run_dir={tmp_path}"])
    summary = transfer.run(cfg)
    assert summary["steps"] == 900 and summary["labels"] == 4
    assert summary["prior_env_id"] == "dmc:walker-stand"
    assert summary["target_env_id"] == "dmc:walker-walk"
    # Stage outputs: the prior SAC run, a loadable policy, the dataset from that policy.
    assert json.loads((tmp_path / "prior_sac" / "summary.json").read_text())["steps"] == 300
    policy = load_policy(tmp_path / "prior_policy.pt", make_env("dmc:walker-walk"))
    assert policy is not None
    data = SuboptimalDataset.load(tmp_path / "prior_data")
    assert len(data) == 300 and data.env_id == "dmc:walker-stand"
    assert data.metadata["policy_checkpoint"] == str(tmp_path / "prior_policy.pt")
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["resolved_feedback"]["sdp"]["enabled"] is True
    assert "chosen" in saved["resolved_feedback"]["note"]
    assert FeedbackStore(tmp_path / "target" / "feedback").num_labels() == 4
    # A finished run is skipped; a run whose target stage is missing reuses stages 1-3.
    assert transfer.run(cfg)["steps"] == 900
    (tmp_path / "summary.json").unlink()
    created = (tmp_path / "prior_data" / "metadata.json").stat().st_mtime_ns
    shutil.rmtree(tmp_path / "target")
    assert transfer.run(cfg)["steps"] == 900
    assert (tmp_path / "prior_data" / "metadata.json").stat().st_mtime_ns == created
    # The folder with other settings is refused, naming them.
    other = compose_config("transfer", [*TINY, "sac.batch_size=8", f"run_dir={tmp_path}"])
    with pytest.raises(SystemExit, match=r"resolved_sac.batch_size: 16 -> 8"):
        transfer.run(other)


def test_smoke_run_of_the_meta_world_pair_reports_success_rates(tmp_path):
    # drawer-open -> door-open: the Meta-World side of both stages (the prior SAC, and the
    # target's transfer preset with disagreement sampling), at the smallest useful size.
    transfer = load_recipe("transfer")
    smaller = {"pair": "drawer", "pairs.drawer.prior_steps": "200", "num_transitions": "200",
               "fb.schedule.learning_steps": "300", "eval_every": "600", "run_dir": str(tmp_path)}
    tiny = dict(o.replace("pairs.walker.", "pairs.drawer.").split("=", 1) for o in TINY)
    cfg = compose_config("transfer", [f"{k}={v}" for k, v in {**tiny, **smaller}.items()])
    summary = transfer.run(cfg)
    assert summary["prior_env_id"] == "metaworld:drawer-open"
    assert summary["target_env_id"] == "metaworld:door-open"
    assert summary["steps"] == 600 and summary["labels"] == 4
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())["resolved_feedback"]
    assert saved["queries"]["sampling"] == "disagreement" and "chosen" in saved["note"]
    # The score of both stages is Meta-World's success rate in %, not the return.
    for run in (tmp_path / "prior_sac", tmp_path / "target"):
        metrics = read_metrics(run)
        rate = metrics["eval/success_rate"][1]
        assert list(metrics["eval/score"][1]) == list(rate) and all(0 <= r <= 100 for r in rate)


def test_arms_naming_one_prior_dir_share_its_policy_and_data(tmp_path):
    transfer = load_recipe("transfer")
    shared = tmp_path / "prior"
    sdp = transfer.run(compose_config("transfer", [*TINY, f"prior_dir={shared}",
                                                   f"run_dir={tmp_path}/sdp"]))
    made = (shared / "prior_data" / "metadata.json").stat().st_mtime_ns
    pebble = transfer.run(compose_config("transfer", [*TINY, "sdp=false", f"prior_dir={shared}",
                                                      f"run_dir={tmp_path}/pebble"]))
    assert (shared / "prior_data" / "metadata.json").stat().st_mtime_ns == made
    assert sdp["prior_score"] == pebble["prior_score"]
    for arm in ("sdp", "pebble"):
        assert not (tmp_path / arm / "prior_sac").exists()
        saved = yaml.safe_load((tmp_path / arm / "config.yaml").read_text())
        assert saved["prior_data"]["path"] == str(shared / "prior_data")
    with pytest.raises(ValueError, match="other settings"):
        transfer.run(compose_config("transfer", [*TINY, "seed=1", f"prior_dir={shared}",
                                                 f"run_dir={tmp_path}/seed1"]))


def test_target_data_arm_skips_the_prior_stages_and_takes_random_steps(tmp_path):
    transfer = load_recipe("transfer")
    cfg = compose_config("transfer", [*TINY, "data=target", "num_transitions=200",
                                      f"run_dir={tmp_path}"])
    summary = transfer.run(cfg)
    # 200 random + 100 exploration + the 500 learning steps: fewer random steps than TINY's
    # 300 shorten the run and leave the learning window as it is.
    assert summary["steps"] == 800 and summary["data"] == "target"
    assert summary["prior_score"] is None
    for stage in ("prior_sac", "prior_policy.pt", "prior_data"):
        assert not (tmp_path / stage).exists()
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    # D_sub is num_transitions random steps on the target task.
    assert saved["prior_data"] is None
    assert saved["resolved_feedback"]["schedule"]["random_steps"] == 200
    with pytest.raises(ValueError, match="data must be"):
        transfer.run(compose_config("transfer", [*TINY, "data=other", f"run_dir={tmp_path}/x"]))


def test_every_config_key_is_read_by_the_recipe():
    source = (RECIPES / "transfer.py").read_text()
    config = yaml.safe_load((RECIPES / "configs" / "transfer.yaml").read_text())
    from sdp_torchrl.agents import SACConfig
    from sdp_torchrl.loop import FeedbackConfig

    for key, value in config.items():
        if key == "hydra":
            continue
        if key == "fb":
            assert_fields_of(FeedbackConfig(), value, "fb")
            assert re.search(rf"cfg\.{key}\b", source)
        elif key in ("sac", "prior_sac"):
            assert set(value) <= set(SACConfig.__dataclass_fields__), (
                f"{key} has keys no config field reads")
            assert re.search(rf"cfg\.{key}\b", source)
        elif key == "pairs":
            assert re.search(r"cfg\.pairs\b", source)
            for pair in value.values():
                for field in pair:
                    assert re.search(rf"pair\.{field}\b", source), f"pairs.*.{field} is never read"
        elif isinstance(value, dict):
            for sub in value:
                assert re.search(rf"cfg\.{key}\.{sub}\b", source), f"{key}.{sub} is never read"
        else:
            assert re.search(rf"cfg\.{key}\b", source), f"{key} is never read"
