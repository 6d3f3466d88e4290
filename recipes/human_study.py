"""The paper's user study for one participant: SDP + PEBBLE and PEBBLE, in a drawn order.

Run::

    python recipes/human_study.py participant=p01 env_id=dmc:cartpole-swingup

Each participant labels both runs (Appendix, Human Subject Study Details). The order is
drawn from the participant id (``sdp_torchrl.human.arm_order``) and recorded in
``runs/human_study/<participant>/study.json`` before anything runs; the runs live in
``run_A`` and ``run_B`` and nothing the participant sees names the method. Each run is the
pebble recipe with ``--config-name human``; re-running the command resumes the unfinished
run (the recipe skips a finished one).

One labelling page serves both runs: the study binds its port once and holds it until the
end, so no other program can take it between the runs, and a tab left open moves from run A
to run B by itself. Once the last query of run B is answered the page shows a final screen,
with the optional survey.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from sdp_torchrl.human import LabelServer, ParticipantForm, StudyPlan, study_texts
from sdp_torchrl.recipes import (
    compose_config,
    human_teacher_config,
    register_resolvers,
    run_pebble,
)

register_resolvers()
CONFIGS = Path(__file__).resolve().parent / "configs"


def compose_run(overrides: list[str]) -> DictConfig:
    """The pebble recipe's ``human`` config with ``overrides``, inside or outside Hydra."""
    return compose_config(CONFIGS, "human", overrides)


def make_page(run_cfg: DictConfig, plan: StudyPlan, study_dir: Path) -> LabelServer:
    """The study's labelling page, not started: the host, port, layout and texts of the
    runs' ``human`` section, the study's token; each run attaches to it in turn."""
    human = human_teacher_config(run_cfg)
    texts = study_texts(plan.env_id, instructions_file=human.instructions_file,
                        advice_file=human.advice_file)
    return LabelServer(None, None, texts, plan.env_id, participant=plan.participant,
                       host=human.host, port=human.port, token=plan.token or None,
                       layout=human.layout, log_file=study_dir / "server.log")


def wait_for_survey(form: ParticipantForm, page: LabelServer) -> None:
    """Waits until the survey is submitted on the page (Ctrl-C skips it: it is optional)."""
    print(f"[study] both runs are done; the page shows the optional survey: {page.url}",
          flush=True)
    try:
        while not form.done.wait(0.5):
            pass
    except KeyboardInterrupt:
        print("[study] survey skipped", flush=True)


def run(cfg: DictConfig,
        run_one: Callable[..., dict[str, Any]] = run_pebble) -> StudyPlan:
    """Runs the participant's two runs in the recorded order; returns the study plan.

    Args:
        cfg: the ``human_study`` config.
        run_one: runs one run's config, given the study's page as ``page=``.
    """
    study_dir = Path(cfg.study_dir)
    plan = StudyPlan.load_or_create(study_dir, cfg.participant, cfg.env_id, seed=cfg.seed,
                                    salt=cfg.salt)
    extra = list(OmegaConf.to_container(cfg.overrides))
    runs = [(name, compose_run(plan.overrides(name, study_dir, extra)))
            for name, _ in plan.runs()]
    page = make_page(runs[0][1], plan, study_dir)
    form = ParticipantForm(study_dir, plan.participant) if cfg.form else None
    page.survey = form
    page.start()  # one socket for the study's whole life: nobody else gets the port
    try:
        for number, (name, run_cfg) in enumerate(runs, start=1):
            # Only the position is printed: the console may be in the participant's view.
            print(f"[study] {plan.participant}: {name.replace('_', ' ')} ({number} of "
                  f"{len(runs)})", flush=True)
            page.next_part(number, len(runs))
            run_one(run_cfg, page=page)
        page.run_done = True  # the final screen, also if the last budget was not spent
        if form is not None and not form.submitted:
            wait_for_survey(form, page)
    finally:
        page.close()
    return plan


@hydra.main(config_path="configs", config_name="human_study", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
