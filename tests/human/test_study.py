"""The study's design: a recorded, reproducible, blinded order of the two runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sdp_torchrl.human import ARMS, StudyPlan, arm_order

RECIPES = Path(__file__).resolve().parents[2] / "recipes"


@pytest.fixture(scope="module")
def human_study():
    sys.path.insert(0, str(RECIPES))
    try:
        import human_study
    finally:
        sys.path.remove(str(RECIPES))
    return human_study


def study_cfg(tmp_path, participant="p01", **changes):
    return OmegaConf.create({"participant": participant, "env_id": "dmc:cartpole-swingup",
                             "seed": 0, "salt": "sdp-human-study", "form": False,
                             "study_dir": str(tmp_path / participant),
                             "overrides": ["human.port=0"], **changes})


def test_the_order_is_reproducible_per_participant_and_varies_across_them():
    orders = {p: arm_order(p) for p in (f"p{i:02d}" for i in range(20))}
    assert all(sorted(order) == sorted(ARMS) for order in orders.values())
    assert {order[0] for order in orders.values()} == set(ARMS)  # both arms come first
    assert orders == {p: arm_order(p) for p in orders}
    assert any(arm_order(p, salt="cohort 2") != orders[p] for p in orders)


@pytest.mark.parametrize("bad", ["", "p 01", "../p01", "a" * 65, "p01;rm"])
def test_unsafe_participant_ids_are_refused(bad):
    with pytest.raises(ValueError, match="participant"):
        arm_order(bad)


def test_the_plan_is_written_once_and_a_different_study_is_refused(tmp_path):
    plan = StudyPlan.load_or_create(tmp_path, "p03", "dmc:cartpole-swingup", seed=1)
    recorded = json.loads((tmp_path / "study.json").read_text())
    assert recorded["order"] == list(arm_order("p03"))
    assert recorded["runs"] == {"run_A": plan.order[0], "run_B": plan.order[1]}
    again = StudyPlan.load_or_create(tmp_path, "p03", "dmc:cartpole-swingup", seed=1)
    assert again == plan
    with pytest.raises(ValueError, match="env_id: recorded"):
        StudyPlan.load_or_create(tmp_path, "p03", "dmc:pendulum-swingup", seed=1)
    (tmp_path / "study.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a readable study file"):
        StudyPlan.load_or_create(tmp_path, "p03", "dmc:cartpole-swingup", seed=1)


def test_a_hand_edited_order_is_refused(tmp_path):
    StudyPlan.new("p04", "dmc:cartpole-swingup").save(tmp_path / "study.json")
    data = json.loads((tmp_path / "study.json").read_text())
    data["order"] = ["pebble", "pebble"]
    (tmp_path / "study.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="once each"):
        StudyPlan.load(tmp_path / "study.json")


@pytest.mark.parametrize("participant", ["p01", "p02", "p05"])
def test_the_runner_runs_both_arms_in_the_recorded_order_under_neutral_names(
        human_study, tmp_path, participant):
    seen = []
    plan = human_study.run(study_cfg(tmp_path, participant), run_one=lambda c, **_: seen.append(c))
    assert [Path(c.run_dir).name for c in seen] == ["run_A", "run_B"]
    assert [c.sdp for c in seen] == [ARMS[arm] for arm in arm_order(participant)]
    assert [c.human.practice_pairs for c in seen] == [2, 0]  # practice before run A only
    for c in seen:
        assert c.fb.queries.teacher == "human" and c.method == "pebble"
        assert c.human.participant == participant and c.human.port == 0
        # Nothing the participant sees (folders, the page's state) names the method.
        assert not {"sdp", "pebble", "base"} & set(Path(c.run_dir).parts[-2:])
    study = json.loads((tmp_path / participant / "study.json").read_text())
    assert tuple(study["order"]) == plan.order == arm_order(participant)


def test_resuming_reuses_the_recorded_order_and_finished_runs_are_skipped(
        human_study, tmp_path):
    cfg = study_cfg(tmp_path, "p06")
    first = human_study.run(cfg, run_one=lambda c, **_: None)
    for name in ("run_A", "run_B"):
        (tmp_path / "p06" / name).mkdir(parents=True)
        (tmp_path / "p06" / name / "summary.json").write_text(json.dumps({"name": name}))
    # The real recipe: a run with a summary.json is finished, so nothing trains.
    assert human_study.run(cfg).order == first.order
    with pytest.raises(ValueError, match="records another study"):
        human_study.run(study_cfg(tmp_path, "p06", seed=3), run_one=lambda c, **_: None)


def test_every_key_of_the_study_config_is_read_and_it_composes(human_study):
    import re

    import yaml
    from hydra import compose, initialize_config_dir

    config = yaml.safe_load((RECIPES / "configs" / "human_study.yaml").read_text())
    source = (RECIPES / "human_study.py").read_text()
    for key in set(config) - {"hydra"}:
        assert re.search(rf"cfg\.{key}\b", source), f"{key} is never read"
    with initialize_config_dir(str(RECIPES / "configs"), version_base="1.3"):
        cfg = compose("human_study", overrides=["participant=p09"])
    assert cfg.study_dir == "runs/human_study/p09" and cfg.form


def test_both_runs_share_one_page_token(tmp_path):
    from sdp_torchrl.human._study import StudyPlan

    plan = StudyPlan.new("p07", "dmc:cartpole-swingup")
    tokens = [[o for o in plan.overrides(name, tmp_path) if o.startswith("human.token=")]
              for name, _ in plan.runs()]
    assert tokens[0] == tokens[1] and len(tokens[0]) == 1
    plan.save(tmp_path / "study.json")
    assert StudyPlan.load(tmp_path / "study.json").token == plan.token
    assert StudyPlan.new("p07", "dmc:cartpole-swingup").token != plan.token


def test_the_study_folder_and_its_plan_are_its_owners_only(human_study, tmp_path):
    human_study.run(study_cfg(tmp_path, "p08"), run_one=lambda c, **_: None)
    folder = tmp_path / "p08"
    # study.json and the runs' config.yaml inside it hold the page's token.
    assert folder.stat().st_mode & 0o777 == 0o700
    assert (folder / "study.json").stat().st_mode & 0o777 == 0o600
    folder.chmod(0o755)  # a study made before: fixed on resume
    human_study.run(study_cfg(tmp_path, "p08"), run_one=lambda c, **_: None)
    assert folder.stat().st_mode & 0o777 == 0o700


# Another user's program taking the page's port (it needs no privilege for that).
SQUAT = """import socket, sys
sock = socket.socket()
sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
try:
    sock.bind(("127.0.0.1", int(sys.argv[1])))
    sock.listen()
except OSError:
    sys.exit(3)
"""


def squat(port):
    """Whether a second process can bind ``port`` now."""
    return subprocess.run([sys.executable, "-c", SQUAT, str(port)]).returncode == 0


def test_the_study_holds_one_listening_socket_for_both_runs(human_study, tmp_path):
    from tests.human.conftest import free_port

    port, seen = free_port(), []

    def run_one(cfg, **kwargs):
        page = kwargs.get("page")
        seen.append((Path(cfg.run_dir).name, squat(port), page,
                     page is not None and page.running and page.port == port))

    human_study.run(study_cfg(tmp_path, "p10", overrides=[f"human.port={port}"]),
                    run_one=run_one)
    # From before run A until after run B (between them too) nobody else gets the port.
    assert [(name, squatted) for name, squatted, _, _ in seen] == [
        ("run_A", False), ("run_B", False)]
    (_, _, page_a, serving_a), (_, _, page_b, serving_b) = seen
    assert serving_a and serving_b and page_a is page_b  # one page, one socket, both runs
    assert squat(port)  # the study is over: the port is free again
