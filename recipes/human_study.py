"""The paper's user study for one participant: SDP + PEBBLE and PEBBLE, in a drawn order.

Run::

    python recipes/human_study.py participant=p01 env_id=dmc:cartpole-swingup

Each participant labels both runs (Appendix, Human Subject Study Details). The order is
drawn from the participant id (``sdp_torchrl.human.arm_order``) and recorded in
``runs/human_study/<participant>/study.json`` before anything runs; the runs live in
``run_A`` and ``run_B`` and nothing the participant sees names the method. Each run is the
pebble recipe with ``--config-name human``; re-running the command resumes the unfinished
run (the recipe skips a finished one). Then the optional survey page is served.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from sdp_torchrl.human import ParticipantForm, StudyPlan
from sdp_torchrl.recipes import compose_config, register_resolvers, run_pebble

register_resolvers()
CONFIGS = Path(__file__).resolve().parent / "configs"


def compose_run(overrides: list[str]) -> DictConfig:
    """The pebble recipe's ``human`` config with ``overrides``, inside or outside Hydra."""
    return compose_config(CONFIGS, "human", overrides)


def serve_form(study_dir: Path, participant: str, port: int) -> None:
    """Serves the survey until it is submitted (Ctrl-C skips it: the survey is optional)."""
    form = ParticipantForm(study_dir, participant, port=port)
    if form.submitted:
        return
    print(f"[study] optional survey for {participant}: {form.start()}", flush=True)
    try:
        while not form.done.wait(0.5):
            pass
    except KeyboardInterrupt:
        print("[study] survey skipped", flush=True)
    finally:
        form.close()


def run(cfg: DictConfig,
        run_one: Callable[[DictConfig], dict[str, Any]] = run_pebble) -> StudyPlan:
    """Runs the participant's two runs in the recorded order; returns the study plan."""
    study_dir = Path(cfg.study_dir)
    plan = StudyPlan.load_or_create(study_dir, cfg.participant, cfg.env_id, seed=cfg.seed,
                                    salt=cfg.salt)
    extra = list(OmegaConf.to_container(cfg.overrides))
    for number, (name, _) in enumerate(plan.runs(), start=1):
        # Only the position is printed: the console may be in the participant's view.
        print(f"[study] {plan.participant}: {name.replace('_', ' ')} ({number} of 2)", flush=True)
        run_one(compose_run(plan.overrides(name, study_dir, extra)))
    if cfg.form:
        serve_form(study_dir, plan.participant, cfg.form_port)
    return plan


@hydra.main(config_path="configs", config_name="human_study", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
