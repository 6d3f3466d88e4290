"""A tiny-budget smoke run of every method's recipe, with and without SDP."""

from __future__ import annotations

import pytest
import yaml

from sdp_torchrl.feedback import FeedbackStore

from ..conftest import requires_cuda
from .conftest import compose_config, load_recipe
from .test_pebble_recipe import TINY

# Method-specific shrinking: MRN's meta step every 200 steps instead of 5 000.
EXTRA = {"rune": [], "surf": [], "mrn": ["+method_args.meta_steps=200"]}


@pytest.fixture(scope="module")
def oracle_dir(tmp_path_factory):
    """A tiny oracle run on cartpole: Deep TAMER's teacher reads its critics."""
    run_dir = tmp_path_factory.mktemp("sac_oracle")
    cfg = compose_config("sac", [
        "env_id=dmc:cartpole-swingup", "experiment=scalar", "sac.hidden_sizes=[16,16]",
        "sac.batch_size=16", "total_steps=100", "random_steps=50", "eval_every=100",
        "eval_episodes=1", "checkpoint_every=100", "log_every=100", "wandb.mode=disabled",
        f"run_dir={run_dir}"])
    load_recipe("sac").run(cfg)
    return run_dir


@pytest.mark.parametrize("sdp", [True, False], ids=["sdp", "base"])
def test_deep_tamer_recipe_smoke(oracle_dir, sdp, tmp_path):
    # Deep TAMER has no state-entropy exploration: TINY's unsup_steps would be refused. Its
    # 200 steps go to the learning window, so that the 5 sessions of 8 ratings fit.
    tiny = [o for o in TINY if not o.startswith(("fb.schedule.unsup_steps",
                                                 "fb.schedule.learning_steps"))]
    tiny.append("fb.schedule.learning_steps=1000")
    cfg = compose_config("deep_tamer", [
        *tiny, f"sdp={str(sdp).lower()}", "fb.queries.budget=40", "fb.queries.per_session=8",
        f"method_args.teacher_checkpoint={oracle_dir}", f"run_dir={tmp_path}"])
    assert (cfg.feedback, cfg.method) == ("scalar", "deep_tamer")
    summary = load_recipe("deep_tamer").run(cfg)
    assert summary["steps"] == 1600 and summary["labels"] == 40
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    # Per state-action feedback: segments of one step, no state-entropy exploration.
    assert saved["resolved_feedback"]["queries"]["segment_length"] == 1
    assert saved["resolved_feedback"]["schedule"]["unsup_steps"] == 0


@pytest.mark.parametrize("sdp", [True, False], ids=["sdp", "base"])
@pytest.mark.parametrize("method", sorted(EXTRA))
def test_method_recipe_smoke(method, sdp, tmp_path):
    recipe = load_recipe(method)
    cfg = compose_config(method, [*TINY, *EXTRA[method], f"sdp={str(sdp).lower()}",
                                  f"run_dir={tmp_path}"])
    assert cfg.method == method
    summary = recipe.run(cfg)
    assert summary["steps"] == 1600 and summary["labels"] == 10
    assert summary["method"] == method
    assert FeedbackStore(tmp_path / "feedback").num_labels() == 10
    saved = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert saved["method"] == method and "resolved_method" in saved


@pytest.mark.parametrize("method", ["rune", "surf", "mrn", "deep_tamer"])
def test_method_configs_set_only_known_options(method):
    from sdp_torchrl.methods import get_method
    from sdp_torchrl.methods._registry import _load

    cfg = compose_config(method, [])
    assert cfg.method == method
    fields = _load(get_method(method).config).__dataclass_fields__
    assert set(cfg.method_args) <= set(fields)


@requires_cuda
@pytest.mark.parametrize("device", ["cpu", "cuda"])
def test_deep_tamer_across_cpu_and_cuda(tmp_path, device):
    """An oracle trained on the GPU teaches a CPU run, and one trained on the CPU a GPU run."""
    oracle_device = "cpu" if device == "cuda" else "cuda"
    oracle = tmp_path / "oracle"
    load_recipe("sac").run(compose_config("sac", [
        "env_id=dmc:cartpole-swingup", "experiment=scalar", "sac.hidden_sizes=[16,16]",
        "sac.batch_size=16", "total_steps=100", "random_steps=50", "eval_every=100",
        "eval_episodes=1", "checkpoint_every=100", "log_every=100", "wandb.mode=disabled",
        f"device={oracle_device}", f"run_dir={oracle}"]))
    tiny = [o for o in TINY if not o.startswith("fb.schedule.unsup_steps")]
    cfg = compose_config("deep_tamer", [
        *tiny, "sdp=false", "fb.queries.budget=40", "fb.queries.per_session=8", f"device={device}",
        f"method_args.teacher_checkpoint={oracle}", f"run_dir={tmp_path / 'run'}"])
    summary = load_recipe("deep_tamer").run(cfg)
    assert summary["steps"] == 1600 and summary["labels"] == 40
