"""How fast a run ran and how busy the machine was: the ``speed`` entry of ``summary.json``.

A run shares its cores with whatever else the machine runs; its env steps per second alone
cannot tell a slow change of code from a busy machine. The load average at the run's start
and end says which.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any


def machine_load() -> float:
    """The machine's 1-minute load average (runnable processes, averaged over all cores)."""
    return float(os.getloadavg()[0])


def phase_steps(feedback: Mapping[str, Any], total_steps: int,
                episode_length: int) -> dict[str, int]:
    """Env steps of each timed phase of a :class:`~sdp_torchrl.loop.HumanInTheLoopTrainer`
    run, keyed by its ``timings`` name.

    Args:
        feedback: the run's feedback config as nested values
            (:meth:`~sdp_torchrl.loop.FeedbackConfig.to_dict`, a ``config.yaml``'s
            ``resolved_feedback``), so finished runs are read the same way.
        total_steps: env steps of the whole run.
        episode_length: the task's episode length (a baseline with an online-only query
            pool and no warm-up collects one episode before its first session).

    Examples:
        >>> from sdp_torchrl.loop import feedback_preset
        >>> fb = feedback_preset("dmc:cartpole-swingup", sdp=True, scale="cpu").to_dict()
        >>> phase_steps(fb, 150_000, 1000)
        {'random': 50000, 'agent_update': 5000, 'feedback_phase': 95000}
    """
    schedule, sdp = feedback["schedule"], feedback["sdp"]
    steps = {"random": min(int(schedule["random_steps"]), total_steps)}
    steps["unsup"] = min(int(schedule["unsup_steps"]), total_steps - steps["random"])
    if sdp["enabled"] and sdp["agent_update"]:
        steps["agent_update"] = int(schedule["agent_update_steps"]
                                    or schedule["feedback_frequency"])
    elif not sdp["enabled"] and schedule.get("warmup_steps"):
        steps["warmup"] = int(schedule["warmup_steps"])
    elif not sdp["enabled"] and feedback["queries"].get("baseline_pool") == "online":
        steps["first_episode"] = int(episode_length)
    steps["feedback_phase"] = total_steps - sum(steps.values())
    return {name: n for name, n in steps.items() if n > 0}


def speed_record(timings: Mapping[str, float], steps: Mapping[str, int], *,
                 load_start: float, load_end: float) -> dict[str, Any]:
    """The ``speed`` entry of a run's summary: env steps per second of each phase that has
    both a step count and a time (a phase's time includes the sessions, evaluations and
    checkpoints inside it), the load average at start and end, and the core count.

    Examples:
        >>> rec = speed_record({"feedback_phase": 50.0}, {"feedback_phase": 4000, "random": 10},
        ...                    load_start=0.5, load_end=2.0)
        >>> rec["env_steps_per_s"], rec["cores"] == os.cpu_count()
        ({'feedback_phase': 80.0}, True)
    """
    rates = {name: n / timings[name] for name, n in steps.items()
             if timings.get(name, 0.0) > 0}
    return {"env_steps_per_s": rates, "load_start": round(load_start, 2),
            "load_end": round(load_end, 2), "cores": os.cpu_count()}


def busy_warning(load: float, jobs: int, cores: int | None = None) -> str | None:
    """A warning when ``jobs`` one-thread runs would share the cores with the work already
    running (``load``, the load average), saying how much slower they will run; None when
    they fit on the free cores.

    Examples:
        >>> busy_warning(0.1, 2, cores=2) is None
        True
        >>> print(busy_warning(2.0, 2, cores=2))  # doctest: +ELLIPSIS
        The machine's load is already 2.0 on 2 cores, so 2 runs find 0.0 free: each will run about 2.0x slower...
    """
    cores = cores or os.cpu_count() or 1
    demand = load + jobs
    if demand <= cores + 0.5:  # half a core of background noise is no contention
        return None
    free = max(cores - load, 0.0)
    return (f"The machine's load is already {load:.1f} on {cores} cores, so {jobs} runs find "
            f"{free:.1f} free: each will run about {demand / cores:.1f}x slower than on idle "
            "cores. Stop the other work, or lower --jobs, for full speed; the study's report "
            "flags runs that ran under 70% of its fastest run's speed.")
