"""The paper's tasks: env ids, suites, evaluation metrics and minimum rewards."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Suite = Literal["dmc", "metaworld"]
Metric = Literal["return", "success_rate"]


@dataclass(frozen=True)
class SuiteSpec:
    """Facts that hold for every task of a benchmark suite.

    Attributes:
        name: the id prefix, ``"dmc"`` or ``"metaworld"``.
        metric: what evaluation reports: the episode return (DMControl) or the success
            rate in % (Meta-World), as in the paper's tables.
        reward_range: the per-step reward bounds documented by the suite. TorchRL's reward
            spec is unbounded, so they are written down here instead of read off it.
        r_min: the minimum per-step reward, the SDP pseudo-label. The paper labels with 0.
        episode_length: the suite's fixed episode length in env steps.
    """

    name: Suite
    metric: Metric
    reward_range: tuple[float, float]
    r_min: float
    episode_length: int


# DMControl rewards lie in [0, 1] per step (dm_control.utils.rewards.tolerance), episodes
# last 1000 steps. Meta-World v3 rewards lie in [0, 10], episodes last 500 steps
# (max_path_length).
SUITES: dict[str, SuiteSpec] = {
    "dmc": SuiteSpec("dmc", "return", (0.0, 1.0), 0.0, 1000),
    "metaworld": SuiteSpec("metaworld", "success_rate", (0.0, 10.0), 0.0, 500),
}


@dataclass(frozen=True)
class TaskSpec:
    """One task of the paper.

    Attributes:
        env_id: ``"dmc:<domain>-<task>"`` or ``"metaworld:<task>"``.
        suite: the suite's shared facts.
        robot: the simulated robot; tasks of one robot share observation and action spaces,
            which the transfer experiment relies on.
        native_name: the name the suite itself uses (``("walker", "walk")`` or
            ``"door-open-v3"``).
    """

    env_id: str
    suite: SuiteSpec
    robot: str
    native_name: tuple[str, str] | str

    @property
    def metric(self) -> Metric:
        return self.suite.metric

    @property
    def r_min(self) -> float:
        return self.suite.r_min

    @property
    def reward_range(self) -> tuple[float, float]:
        return self.suite.reward_range

    @property
    def episode_length(self) -> int:
        return self.suite.episode_length

    @property
    def short_name(self) -> str:
        """The id without the suite prefix, e.g. ``"walker-walk"``."""
        return self.env_id.split(":", 1)[1]


def _dmc(domain: str, task: str) -> TaskSpec:
    return TaskSpec(f"dmc:{domain}-{task}", SUITES["dmc"], domain, (domain, task))


def _mw(task: str) -> TaskSpec:
    # Every Meta-World task uses the same Sawyer arm with a 39-d observation and 4-d action.
    return TaskSpec(f"metaworld:{task}", SUITES["metaworld"], "sawyer", f"{task}-v3")


TASKS: dict[str, TaskSpec] = {
    t.env_id: t
    for t in (
        _dmc("walker", "walk"),
        _dmc("walker", "stand"),
        _dmc("cheetah", "run"),
        _dmc("quadruped", "walk"),
        _dmc("quadruped", "run"),
        _dmc("cartpole", "swingup"),
        _dmc("pendulum", "swingup"),
        _mw("hammer"),
        _mw("door-unlock"),
        _mw("door-lock"),
        _mw("drawer-open"),
        _mw("window-open"),
        _mw("door-open"),
    )
}


class UnknownEnvError(ValueError):
    """Raised for an env id that is not one of the paper's tasks."""


def get_task(env_id: str) -> TaskSpec:
    """Looks up a task by id, failing with the list of known ids.

    Args:
        env_id: e.g. ``"dmc:cartpole-swingup"`` or ``"metaworld:drawer-open"``.

    Returns:
        The task's :class:`TaskSpec`.

    Raises:
        UnknownEnvError: if the id is not known; the message lists every known id.

    Examples:
        >>> get_task("dmc:walker-walk").metric
        'return'
    """
    try:
        return TASKS[env_id]
    except KeyError:
        known = "\n  ".join(TASKS)
        hint = ""
        if ":" not in str(env_id):
            hint = " Ids carry a suite prefix, e.g. 'dmc:walker-walk' or 'metaworld:hammer'."
        raise UnknownEnvError(
            f"Unknown env id {env_id!r}.{hint} Known ids:\n  {known}"
        ) from None
