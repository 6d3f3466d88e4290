"""Reading the human study back: one record per participant, both runs and the survey.

``recipes/human_study.py`` writes, per participant, ``<root>/<folder>/study.json`` (which
arm ``run_A`` and ``run_B`` are), the two pebble-recipe run folders and, if the
participant answered it, ``participant.json`` (the demographic survey). A study folder
that cannot be read is an error naming the file and the fix; a run still in progress is
loaded with ``finished=False`` so that the tables can leave it out and say so.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sdp_torchrl.analysis._runs import RunRecord, read_run
from sdp_torchrl.analysis._stats import auc, final_score
from sdp_torchrl.human import (
    FIELDS,
    MULTI_FIELDS,
    PARTICIPANT_FILE,
    RUN_NAMES,
    STUDY_FILE,
    StudyPlan,
    validate_form,
)

SDP_ARM, PEBBLE_ARM = "sdp_pebble", "pebble"  # the arm names of study.json's order


@dataclass(frozen=True)
class ParticipantRecord:
    """One participant's study: the SDP + PEBBLE run, the PEBBLE run and the survey.

    Attributes:
        participant: the pseudonym recorded in ``study.json``.
        env_id: the task both runs trained on.
        study_dir: the participant's folder.
        order: the arm of ``run_A``, then of ``run_B`` (``"sdp_pebble"`` / ``"pebble"``).
        sdp_run: the SDP + PEBBLE run (its ``steps`` and ``scores`` are the curve).
        pebble_run: the PEBBLE run.
        labels: labels each arm received (``summary.json``), keyed by arm; None while the
            run is unfinished.
        survey: the survey answers (``age_range``, ``gender``, ``education``,
            ``expertise``, ``ethnicity``), or None if the participant skipped it.
    """

    participant: str
    env_id: str
    study_dir: Path
    order: tuple[str, str]
    sdp_run: RunRecord
    pebble_run: RunRecord
    labels: dict[str, int | None]
    survey: dict[str, Any] | None

    @property
    def finished(self) -> bool:
        """Both runs wrote their ``summary.json``."""
        return self.sdp_run.finished and self.pebble_run.finished

    @property
    def unfinished_runs(self) -> list[str]:
        """``"run_A (pebble)"``-style names of the runs still without a ``summary.json``."""
        runs = {SDP_ARM: self.sdp_run, PEBBLE_ARM: self.pebble_run}
        return [f"{name} ({arm})" for name, arm in zip(RUN_NAMES, self.order, strict=True)
                if not runs[arm].finished]

    @property
    def sdp_final(self) -> float:
        """SDP + PEBBLE's last evaluation (NaN before its first)."""
        return _final(self.sdp_run)

    @property
    def pebble_final(self) -> float:
        """PEBBLE's last evaluation (NaN before its first)."""
        return _final(self.pebble_run)

    @property
    def sdp_auc(self) -> float:
        """SDP + PEBBLE's AUC over its whole curve (tables cut both arms to one length)."""
        return auc(self.sdp_run.scores)

    @property
    def pebble_auc(self) -> float:
        """PEBBLE's AUC over its whole curve (tables cut both arms to one length)."""
        return auc(self.pebble_run.scores)


def _final(run: RunRecord) -> float:
    return final_score(run.scores) if len(run.scores) else float("nan")


def read_survey(path: str | Path, participant: str) -> dict[str, Any] | None:
    """The survey answers in ``path`` (as :class:`~sdp_torchrl.human.ParticipantForm`
    writes them, wrapped with ``participant`` and ``submitted``), or None if absent.

    Args:
        path: the participant's ``participant.json``.
        participant: the pseudonym the file must name (its study's).

    Raises:
        ValueError: the file is not JSON, names another participant, or an answer is
            missing or outside the survey's options.

    Examples:
        >>> read_survey("/nonexistent/participant.json", "p01") is None
        True
    """
    path = Path(path)
    if not path.exists():
        return None
    fix = ("fix the file or move it out of the study folder (the participant then counts "
           "as having skipped the survey)")
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict):
            raise ValueError("not a JSON object")
        if record.get("participant", participant) != participant:
            raise ValueError(f"it names participant {record['participant']!r}, but the "
                             f"study is {participant!r}'s")
        answers = validate_form({k: record.get(k) for k in (*FIELDS, *MULTI_FIELDS)})
    except ValueError as exc:  # json.JSONDecodeError is a ValueError
        raise ValueError(f"{path} is not a readable survey record ({exc}); {fix}.") from exc
    return answers


def _read_arm(plan: StudyPlan, study_dir: Path, name: str) -> tuple[RunRecord, int | None]:
    """One of the plan's runs and its label count, checked against the plan."""
    run_dir = study_dir / name
    arm = dict(plan.runs())[name]
    if not ((run_dir / "config.yaml").exists() and (run_dir / "metrics.csv").exists()):
        raise ValueError(
            f"{run_dir} ({arm}, recorded in {study_dir / STUDY_FILE}) holds no run: finish the "
            f"study with `python recipes/human_study.py participant={plan.participant} "
            f"env_id={plan.env_id}`, or move {study_dir} out of the study root.")
    summary = run_dir / "summary.json"
    try:
        run = read_run(run_dir)
    except ValueError:
        if summary.exists():
            raise
        # Started but not evaluated yet: the plan says what the run is; an empty curve.
        empty = np.zeros(0)
        run = RunRecord(run_dir=run_dir, env_id=plan.env_id, method="pebble",
                        feedback="preference", sdp=plan.sdp(name), seed=plan.seed,
                        steps=empty, scores=empty, finished=False)
    if run.sdp != plan.sdp(name) or run.env_id != plan.env_id:
        raise ValueError(
            f"{run_dir}/config.yaml has env_id={run.env_id}, sdp={run.sdp}, but "
            f"{study_dir / STUDY_FILE} records {name} as {arm} on {plan.env_id}: the run does "
            "not belong to this study; restore the matching study.json or run folder.")
    labels = json.loads(summary.read_text()).get("labels") if run.finished else None
    return run, labels


def load_participant(study_dir: str | Path) -> ParticipantRecord:
    """One participant's folder, as ``recipes/human_study.py`` writes it.

    Args:
        study_dir: the folder holding ``study.json``, ``run_A``, ``run_B`` and, optionally,
            ``participant.json``.

    Raises:
        ValueError: ``study.json`` or ``participant.json`` is corrupt, a run folder is
            missing, or a run's config disagrees with the plan (each message names the
            file and the fix).
    """
    study_dir = Path(study_dir)
    plan = StudyPlan.load(study_dir / STUDY_FILE)
    runs, labels = {}, {}
    for name, arm in plan.runs():
        runs[arm], labels[arm] = _read_arm(plan, study_dir, name)
    return ParticipantRecord(
        participant=plan.participant, env_id=plan.env_id, study_dir=study_dir,
        order=plan.order, sdp_run=runs[SDP_ARM], pebble_run=runs[PEBBLE_ARM], labels=labels,
        survey=read_survey(study_dir / PARTICIPANT_FILE, plan.participant))


def load_study(root: str | Path) -> list[ParticipantRecord]:
    """Every participant folder directly under ``root`` (``runs/human_study``), sorted by
    task, then participant. Unfinished participants are included (``finished=False``).

    Args:
        root: the study root; each participant's folder holds a ``study.json``.

    Raises:
        ValueError: a participant folder cannot be read (see :func:`load_participant`), a
            folder holds ``run_A``/``run_B`` but no ``study.json`` (which arm is which is
            then unknown), or a participant appears twice on one task.

    Examples:
        >>> import tempfile
        >>> load_study(tempfile.mkdtemp())
        []
    """
    root = Path(root)
    records = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        if (folder / STUDY_FILE).exists():
            records.append(load_participant(folder))
        elif any((folder / name).is_dir() for name in RUN_NAMES):
            raise ValueError(f"{folder} holds study runs but no {STUDY_FILE}, so which run is "
                             f"SDP + PEBBLE is unknown; restore its {STUDY_FILE} or move the "
                             "folder out of the study root.")
    seen: dict[tuple[str, str], Path] = {}
    for r in records:
        key = (r.env_id, r.participant)
        if key in seen:
            raise ValueError(f"{r.participant} appears twice on {r.env_id} ({seen[key]} and "
                             f"{r.study_dir}); move one of the two out of the study root.")
        seen[key] = r.study_dir
    return sorted(records, key=lambda r: (r.env_id, r.participant))
