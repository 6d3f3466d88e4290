import inspect
import json
import re
import shutil

import pytest
import yaml

from sdp_torchrl.feedback import FeedbackStore
from sdp_torchrl.recipes import run_pebble
from sdp_torchrl.training import read_metrics

from ..conftest import requires_cuda
from .conftest import RECIPES, assert_fields_of, compose_config, load_recipe

TINY = ["fb.schedule.learning_steps=800", "fb.schedule.random_steps=600", "fb.schedule.unsup_steps=200",
        "fb.schedule.agent_update_steps=200", "fb.schedule.feedback_frequency=200",
        "fb.queries.per_session=4", "fb.queries.budget=10", "fb.sdp.pretrain_max_epochs=2",
        "fb.reward_model.max_epochs=3", "fb.reward_model.hidden_sizes=[16,16]",
        "fb.schedule.reset_updates=5", "sac.hidden_sizes=[16,16]", "sac.batch_size=16",
        # One evaluation, at the end: a cartpole episode is 1000 steps, a TINY run 1600.
        "eval_every=1600", "eval_episodes=1", "wandb.mode=disabled", "progress=false", "plot=false"]


@pytest.fixture(scope="module")
def pebble():
    return load_recipe("pebble")


@pytest.fixture(scope="module")
def finished_sdp_run(pebble, tmp_path_factory):
    """One finished TINY SDP + PEBBLE run and its summary, trained once for the tests that
    read one or build on one; a test that writes into it works on a copy."""
    run_dir = tmp_path_factory.mktemp("finished_sdp")
    summary = pebble.run(compose_config("pebble", [*TINY, "sdp=true", f"run_dir={run_dir}"]))
    return run_dir, summary


@pytest.mark.parametrize("variant", [
    ["sdp=true", "feedback=preference"],
    ["sdp=false", "feedback=preference", "fb.queries.sampling=disagreement"],
    ["sdp=true", "feedback=scalar", "fb.sdp.pretrain_form=segment_sum",
     "fb.queries.segment_length=20"],
    ["sdp=false", "feedback=scalar"],
])
def test_smoke_run_of_every_variant(pebble, tmp_path, variant, capsys):
    # Evaluations every 800 steps: the schedule's grid is checked below.
    cfg = compose_config("pebble", [*TINY, *variant, "eval_every=800", f"run_dir={tmp_path}"])
    summary = pebble.run(cfg)
    assert summary["steps"] == 1600
    # The preset's note names its own budget; the run says the command replaced it.
    printed = capsys.readouterr().out
    assert "overridden on the command line: " in printed and "budget=10" in printed
    # Budget accounting: never exceeded; the scripted oracle skips nothing.
    assert summary["labels"] == 10
    store = FeedbackStore(tmp_path / "feedback")
    kind = "preference" if "feedback=preference" in variant else "scalar"
    assert store.num_labels() == 10 and len(store.training_set(kind)) == 10
    metrics = read_metrics(tmp_path)
    steps, _ = metrics["eval/score"]
    assert list(steps) == [800, 1600]
    assert "reward_model/true_corr" in metrics
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["resolved_feedback"]["sdp"]["enabled"] == ("sdp=true" in variant)
    assert json.loads((tmp_path / "summary.json").read_text())["labels"] == 10
    # A finished run is skipped.
    assert pebble.run(cfg)["steps"] == 1600


def test_sdp_pseudo_labels_never_reach_the_store_or_the_budget(finished_sdp_run):
    run_dir, summary = finished_sdp_run
    store = FeedbackStore(run_dir / "feedback")
    # 600 + 200 pseudo-labelled transitions went into pre-training; only the budget's 10
    # teacher labels here.
    assert summary["labels"] == 10
    assert store.num_labels() == 10 and store.num_queries == 10
    answers = store.answers()
    assert {a["teacher"] for a in answers} == {"oracle"}
    assert all(a["label"] in (0.0, 0.5, 1.0) for a in answers)


def test_every_config_key_is_read_by_the_recipe_or_the_presets():
    # recipes/pebble.py runs sdp_torchrl.recipes.run_pebble: its module reads the keys.
    source = inspect.getsource(inspect.getmodule(run_pebble))
    config = yaml.safe_load((RECIPES / "configs" / "pebble.yaml").read_text())
    from sdp_torchrl.agents import SACConfig
    from sdp_torchrl.loop import FeedbackConfig

    for key, value in config.items():
        if key == "hydra":
            continue
        if key == "fb":
            assert_fields_of(FeedbackConfig(), value, "fb")
            assert re.search(rf"cfg\.{key}\b", source)
        elif key == "sac":
            assert set(value) <= set(SACConfig.__dataclass_fields__), (
                f"{key} has keys no config field reads")
            assert re.search(rf"cfg\.{key}\b", source)
        elif isinstance(value, dict):
            for sub in value:
                assert re.search(rf"cfg\.{key}\.{sub}\b", source), f"{key}.{sub} is never read"
        else:
            assert re.search(rf"cfg\.{key}\b", source), f"{key} is never read"


def test_true_reward_never_reaches_the_learner(pebble, tmp_path, monkeypatch):
    """The agent's critic reads the learned reward in every phase after exploration."""
    from sdp_torchrl.loop import HumanInTheLoopTrainer

    keys = []
    original = HumanInTheLoopTrainer.feedback_session

    def spy(self):
        keys.append(self.agent.reward_key)
        return original(self)

    monkeypatch.setattr(HumanInTheLoopTrainer, "feedback_session", spy)
    cfg = compose_config("pebble", [*TINY, "sdp=false", f"run_dir={tmp_path}"])
    pebble.run(cfg)
    assert keys and set(keys) == {"learned_reward"}


def test_a_crashed_run_resumes_without_losing_or_repeating_labels(pebble, tmp_path, monkeypatch):
    from sdp_torchrl.loop import HumanInTheLoopTrainer

    original = HumanInTheLoopTrainer.feedback_session
    calls = {"n": 0}

    def crash_on_third(self):
        calls["n"] += 1
        if calls["n"] == 3:
            # Two queries are persisted, then the process dies before they are answered.
            self.store.add_queries(self.pool.sample_pairs(2), env_step=self.step,
                                   session=self.sessions + 1, kind="preference")
            raise KeyboardInterrupt
        return original(self)

    overrides = [*TINY, "sdp=true", f"run_dir={tmp_path}"]
    monkeypatch.setattr(HumanInTheLoopTrainer, "feedback_session", crash_on_third)
    with pytest.raises(KeyboardInterrupt):
        pebble.run(compose_config("pebble", overrides))
    crashed = FeedbackStore(tmp_path / "feedback")
    assert crashed.num_labels() == 8 and len(crashed.pending()) == 2
    monkeypatch.setattr(HumanInTheLoopTrainer, "feedback_session", original)
    summary = pebble.run(compose_config("pebble", overrides))
    assert summary["steps"] == 1600 and summary["labels"] == 10
    store = FeedbackStore(tmp_path / "feedback")
    assert store.num_queries == 10 and not store.pending()
    steps, _ = read_metrics(tmp_path)["eval/score"]
    assert steps[-1] == 1600


@requires_cuda
def test_smoke_run_on_cuda(pebble, tmp_path):
    cfg = compose_config("pebble", [*TINY, "device=cuda", f"run_dir={tmp_path}"])
    summary = pebble.run(cfg)
    assert summary["steps"] == 1600 and summary["labels"] == 10
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["resolved_device"].startswith("cuda:")
    # The feedback store on disk holds CPU tensors only, whatever device trained.
    store = FeedbackStore(tmp_path / "feedback")
    pairs = store.training_set("preference")
    assert {v.device.type for v in pairs.values(True, True)} == {"cpu"}


def test_a_run_with_the_settings_of_a_finished_run_copies_it(pebble, finished_sdp_run,
                                                            tmp_path):
    # The finished run, as if it had trained in grid_a (run_dir is not a setting).
    shutil.copytree(finished_sdp_run[0], tmp_path / "grid_a" / "sdp")
    trained = finished_sdp_run[1]
    again = compose_config("pebble", [*TINY, "sdp=true", f"run_dir={tmp_path}/grid_b/sdp",
                                      f"reuse={tmp_path}", "plot=true"])  # not a setting
    copied = pebble.run(again)
    assert copied["reused_from"] == str(tmp_path / "grid_a" / "sdp")
    assert copied["final_score"] == trained["final_score"]
    assert read_metrics(tmp_path / "grid_b" / "sdp")["eval/score"][1].tolist() == \
        read_metrics(tmp_path / "grid_a" / "sdp")["eval/score"][1].tolist()
    assert not (tmp_path / "grid_b" / "sdp" / "checkpoint").exists()  # nothing trained
    other_seed = compose_config("pebble", [*TINY, "sdp=true", "seed=1", "fb.schedule.learning_steps=200",
                                           f"run_dir={tmp_path}/grid_b/seed1", f"reuse={tmp_path}"])
    assert "reused_from" not in pebble.run(other_seed)


def test_reuse_must_name_a_folder(pebble, tmp_path):
    cfg = compose_config("pebble", [*TINY, "reuse=true", f"run_dir={tmp_path}"])
    with pytest.raises(ValueError, match="reuse must be a folder"):
        pebble.run(cfg)


def test_a_run_dir_holding_a_run_with_other_settings_is_refused_before_anything_runs(
        pebble, finished_sdp_run, tmp_path):
    shutil.copytree(finished_sdp_run[0], tmp_path, dirs_exist_ok=True)
    summary = (tmp_path / "summary.json").read_bytes()
    other = compose_config("pebble", [*TINY, "sdp=true", "sac.batch_size=32", f"run_dir={tmp_path}"])
    with pytest.raises(SystemExit, match=r"resolved_sac.batch_size: 16 -> 32"):
        pebble.run(other)
    assert (tmp_path / "summary.json").read_bytes() == summary  # the old run is untouched
    # A longer run of the same settings is allowed (finished: skipped, as before).
    longer = compose_config("pebble", [*TINY, "sdp=true", "fb.schedule.learning_steps=1200",
                                           f"run_dir={tmp_path}"])
    assert pebble.run(longer)["final_score"] == json.loads(summary)["final_score"]


@pytest.mark.parametrize("name", ["pebble", "rune", "surf", "mrn", "deep_tamer", "human",
                                  "transfer"])
def test_a_feedback_run_has_one_length_setting(name):
    """fb.schedule.learning_steps alone sets a feedback run's length: no recipe config has a
    total_steps, and the builders take none."""
    import inspect

    from sdp_torchrl.loop import HumanInTheLoopTrainer, build_parts

    assert "total_steps" not in compose_config(name, [])
    assert "learning_steps" in compose_config(name, []).fb.schedule
    for builder in (build_parts, HumanInTheLoopTrainer.build):
        assert "total_steps" not in inspect.signature(builder).parameters
