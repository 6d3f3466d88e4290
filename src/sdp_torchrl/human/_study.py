"""The user study's design: each participant labels an SDP + PEBBLE run and a PEBBLE run.

The paper (Appendix, Human Subject Study Details) has every participant give preferences
to a run of both algorithms. Here the order of the two runs is drawn per participant and
written down before the first run starts, and the runs are named ``run_A`` / ``run_B`` by
position only, so neither folder names nor the page tell the participant which is which.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
from dataclasses import asdict, dataclass
from pathlib import Path

from sdp_torchrl.human._journal import now_iso, open_private, private_dir

STUDY_FILE = "study.json"
PARTICIPANT_FILE = "participant.json"
# The two arms compared in the study (Section "Human feedback experiments"): the pebble
# recipe's ``sdp`` switch is the only difference between them.
ARMS: dict[str, bool] = {"sdp_pebble": True, "pebble": False}
RUN_NAMES = ("run_A", "run_B")
_PARTICIPANT = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_FORMAT = "sdp_torchrl.human_study"


def check_participant(participant: str) -> str:
    """``participant`` if it is a safe pseudonym (used in paths and config overrides).

    Raises:
        ValueError: it is empty, too long, or has characters other than letters, digits,
            ``_`` and ``-``.
    """
    if not isinstance(participant, str) or not _PARTICIPANT.match(participant):
        raise ValueError(f"participant must be 1-64 letters, digits, '_' or '-' (a pseudonym, "
                         f"never a name); got {participant!r}.")
    return participant


def arm_order(participant: str, salt: str = "sdp-human-study") -> tuple[str, str]:
    """The two arms in the order ``participant`` labels them.

    Drawn from a SHA-256 of ``salt`` and the participant id: reproducible on any machine
    and Python version (unlike ``hash``), about half the participants start with each arm,
    and a new ``salt`` gives a new assignment for a new cohort.

    Args:
        participant: the participant's pseudonym.
        salt: the study's secret; change it per cohort.

    Examples:
        >>> arm_order("p01") == arm_order("p01")
        True
        >>> sorted(arm_order("p01"))
        ['pebble', 'sdp_pebble']
    """
    digest = hashlib.sha256(f"{salt}\0{check_participant(participant)}".encode()).digest()
    first, second = sorted(ARMS)
    return (first, second) if digest[0] & 1 else (second, first)


@dataclass(frozen=True)
class StudyPlan:
    """One participant's study: the task, the seed and which arm each run is.

    Args:
        participant: the participant's pseudonym.
        env_id: the task both runs train on.
        seed: the training seed of both runs (the paper: one seed of each algorithm).
        salt: the salt :func:`arm_order` drew the order with.
        order: the arm of ``run_A``, then of ``run_B``.
        created: when the plan was written (ISO 8601, UTC).
        token: the page's secret, shared by both runs so the participant keeps one URL
            (an open page survives the switch from run A to run B).

    Examples:
        >>> plan = StudyPlan.new("p01", "dmc:cartpole-swingup", seed=0)
        >>> [name for name, _ in plan.runs()]
        ['run_A', 'run_B']
    """

    participant: str
    env_id: str
    seed: int
    salt: str
    order: tuple[str, str]
    created: str
    token: str = ""

    @classmethod
    def new(cls, participant: str, env_id: str, *, seed: int = 0,
            salt: str = "sdp-human-study") -> StudyPlan:
        """A fresh plan, its order drawn by :func:`arm_order`."""
        return cls(check_participant(participant), env_id, int(seed), salt,
                   arm_order(participant, salt), now_iso(), secrets.token_hex(16))

    def runs(self) -> list[tuple[str, str]]:
        """``(run name, arm)`` in the order they are labelled."""
        return list(zip(RUN_NAMES, self.order, strict=True))

    def sdp(self, run_name: str) -> bool:
        """Whether ``run_name`` (``"run_A"`` or ``"run_B"``) is the SDP + PEBBLE run."""
        return ARMS[dict(self.runs())[run_name]]

    def overrides(self, run_name: str, study_dir: str | os.PathLike,
                  extra: list[str] | tuple[str, ...] = ()) -> list[str]:
        """Overrides of the pebble recipe's ``human`` config for one run.

        Args:
            run_name: ``"run_A"`` or ``"run_B"``.
            study_dir: the participant's study folder (the runs go inside it).
            extra: further overrides for both runs (``scale=paper``, ``human.port=...``).
        """
        out = [f"env_id={self.env_id}", f"seed={self.seed}",
               f"sdp={str(self.sdp(run_name)).lower()}",
               f"human.participant={self.participant}",
               f"run_dir={Path(study_dir) / run_name}", *extra]
        if self.token:
            out.append(f"human.token={self.token}")
        if run_name != RUN_NAMES[0]:
            out.append("human.practice_pairs=0")  # practised once, before the first run
        return out

    def save(self, path: str | os.PathLike) -> None:
        """Writes the plan as JSON (temp file, then an atomic rename), readable by its owner
        only (0600, in a 0700 folder): it holds the page's token."""
        path = Path(path)
        private_dir(path.parent)
        tmp = path.with_name(f".{path.name}.tmp")
        with open_private(tmp, "w", encoding="utf-8") as handle:
            handle.write(json.dumps({"format": _FORMAT, **asdict(self),
                                     "runs": dict(self.runs())}, indent=2) + "\n")
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> StudyPlan:
        """Reads a plan written by :meth:`save`.

        Raises:
            ValueError: the file is not a study plan or is corrupt.
        """
        try:
            data = json.loads(Path(path).read_text())
            if data.get("format") != _FORMAT:
                raise ValueError("not a study file")
            plan = cls(data["participant"], data["env_id"], int(data["seed"]), data["salt"],
                       tuple(data["order"]), data["created"], data.get("token", ""))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"{path} is not a readable study file ({exc}); restore it or "
                             "move it away to start this participant's study afresh.") from exc
        if sorted(plan.order) != sorted(ARMS):
            raise ValueError(f"{path}: order must hold {sorted(ARMS)} once each, "
                             f"got {list(plan.order)}.")
        return plan

    @classmethod
    def load_or_create(cls, study_dir: str | os.PathLike, participant: str, env_id: str, *,
                       seed: int = 0, salt: str = "sdp-human-study") -> StudyPlan:
        """The participant's plan from ``study_dir/study.json``, written first if missing.

        Resuming with another task, seed or salt than the recorded ones is refused: the
        runs already on disk belong to the recorded plan. ``study_dir`` is made readable by
        its owner only (0700): the plan and the runs' ``config.yaml`` hold the page's token.

        Raises:
            ValueError: the recorded plan disagrees with the arguments, or is corrupt.
        """
        path = private_dir(study_dir) / STUDY_FILE
        if not path.exists():
            plan = cls.new(participant, env_id, seed=seed, salt=salt)
            plan.save(path)
            return plan
        plan = cls.load(path)
        asked = {"participant": participant, "env_id": env_id, "seed": int(seed), "salt": salt}
        wrong = {k: (getattr(plan, k), v) for k, v in asked.items() if getattr(plan, k) != v}
        if wrong:
            detail = ", ".join(f"{k}: recorded {old!r}, given {new!r}"
                               for k, (old, new) in wrong.items())
            raise ValueError(f"{path} records another study ({detail}). Use another "
                             "study_dir, or the recorded values to resume.")
        return plan
