"""One recipe run in its own process, for the benchmarks that run grids of them: skipped
when its result file exists, and summarised into that file when it finishes."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

from sdp_torchrl.analysis import result_curves
from sdp_torchrl.training import read_metrics


def run_recipe_process(script: Path, overrides: list[str], run_dir: Path, result: Path, *,
                       root: Path) -> dict[str, Any]:
    """Runs one recipe process (one torch thread, quiet) unless ``result`` exists; writes
    and returns its result.

    The process's output goes to ``run_dir`` with the suffix ``.log``. A run whose metrics
    lie in ``run_dir/target`` (the transfer recipe's target run) is read from there.

    Args:
        script: the recipe file (``recipes/pebble.py``, ``recipes/transfer.py``, ...).
        overrides: Hydra overrides of the run (``run_dir`` and the quiet flags are added).
        run_dir: the run's folder (the recipe resumes from it).
        result: the JSON file written when the run finishes.
        root: the repository root: the process's working folder, and what the recorded
            command and run folder are written relative to.

    Returns:
        The result: the command (as a reader reruns it from ``root``), the ``eval/score``
        curve, final score, AUC (:func:`~sdp_torchrl.analysis.result_curves`) and the
        run's summary.

    Raises:
        RuntimeError: when the process fails; the message names its log.
    """
    if result.exists():
        return json.loads(result.read_text())
    command = [sys.executable, str(script), *overrides, f"run_dir={run_dir}",
               "threads=1", "progress=false", "wandb.mode=disabled"]
    log = run_dir.with_suffix(".log")
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as out:
        proc = subprocess.run(command, cwd=root, stdout=out, stderr=subprocess.STDOUT)
    if proc.returncode:
        raise RuntimeError(f"{shlex.join(command)} failed ({proc.returncode}); see {log}")
    summary_dir = run_dir / "target" if (run_dir / "target").is_dir() else run_dir
    metrics = read_metrics(summary_dir)
    # As a reader reruns it from the repository root.
    rerun = shlex.join(command).replace(sys.executable, "python").replace(f"{root}/", "")
    summary = json.loads((run_dir / "summary.json").read_text())
    if "run_dir" in summary:  # this machine's path, as the command names it
        summary["run_dir"] = summary["run_dir"].replace(f"{root}/", "")
    out = {"command": rerun, **result_curves(metrics), "summary": summary}
    result.parent.mkdir(parents=True, exist_ok=True)
    result.write_text(json.dumps(out, indent=2))
    return out
