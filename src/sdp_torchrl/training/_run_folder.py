"""A recipe's run folder: whether it finished, its ``config.yaml``, the reuse of a finished run
with the same settings, and ``summary.json``, written last."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf

from sdp_torchrl.training._reuse import (
    changed_settings,
    config_key,
    copy_finished_run,
    find_finished_run,
)
from sdp_torchrl.utils import write_text_atomic

# Draws a run's figure into its folder and returns the file (analysis.plot_curve, bound to a
# title): passed in, because the analysis package reads runs and so sits above this one.
Plot = Callable[[Path], Path]


class RunFolder:
    """The folder of one recipe run, and the rules every recipe follows with it.

    A run is finished once ``summary.json`` exists: it is written last and atomically, so a
    folder with a summary holds the whole run, and re-running the same command skips it.
    ``config.yaml`` holds the resolved config; its text decides, through
    :func:`~sdp_torchrl.training.config_key`, which finished runs elsewhere computed the
    same thing and may be copied instead of training again.

    Args:
        path: the run's folder (created when the config is written).
        tag: the recipe's name, printed as ``[tag]``.

    Examples:
        >>> import tempfile
        >>> folder = RunFolder(tempfile.mkdtemp(), "sac")
        >>> folder.finished() is None
        True
        >>> text = folder.write_config({"env_id": "dmc:cartpole-swingup", "seed": 0})
        >>> folder.finish({"steps": 100})["steps"]
        100
        >>> folder.finished()["steps"]  # doctest: +ELLIPSIS
        Run in ... already finished; nothing to do.
        100
    """

    #: What every recipe's resume may change: the run's length (a larger ``total_steps``
    #: or ``learning_steps`` trains it further), and the threads and device it runs on.
    ALWAYS_RESUMABLE = ("total_steps", "resolved_feedback.schedule.learning_steps", "threads",
                        "resolved_device")

    def __init__(self, path: str | Path, tag: str) -> None:
        self.path = Path(path)
        self.tag = tag

    @property
    def summary_path(self) -> Path:
        return self.path / "summary.json"

    def finished(self) -> dict[str, Any] | None:
        """The summary of a finished run in this folder (saying so), else None."""
        if not self.summary_path.exists():
            return None
        print(f"Run in {self.path} already finished; nothing to do.")
        return json.loads(self.summary_path.read_text())

    def check_same_settings(self, resolved: Mapping[str, Any], *,
                            may_change: tuple[str, ...] = ()) -> None:
        """Refuses a folder that holds a run (finished or checkpointed) with other settings.

        Without this, re-running with changed settings would silently return the old run's
        summary, or resume its checkpoint under the new settings. A run made by other code
        (``code_version``) resumes with a printed warning. The keys of
        :attr:`ALWAYS_RESUMABLE` may always differ.

        Args:
            resolved: the new run's resolved config, as :meth:`write_config` takes it.
            may_change: further dotted keys this recipe lets a resume change (e.g. how it
                logs, or how a human teacher's page is served).

        Raises:
            SystemExit: naming the folder, each changed setting (old -> new) and the fix.
        """
        path = self.path / "config.yaml"
        if not path.exists():
            return
        # Through YAML, as write_config stores it, so both sides hold the same types.
        new = yaml.safe_load(OmegaConf.to_yaml(resolved))
        try:
            old = yaml.safe_load(path.read_text())
            changed = changed_settings(old, new, may_change=(*self.ALWAYS_RESUMABLE, *may_change))
        except (ValueError, yaml.YAMLError) as err:
            raise SystemExit(f"[{self.tag}] {path} cannot be read ({err}); delete {self.path} "
                             "or choose another run_dir.") from None
        if changed:
            shown = "\n  ".join(changed[:12]) + ("\n  ..." if len(changed) > 12 else "")
            raise SystemExit(
                f"[{self.tag}] {self.path} holds a run with other settings:\n  {shown}\n"
                f"Choose another run_dir for these settings, or delete {self.path} to start "
                "this one over.")
        old_code, new_code = old.get("code_version"), new.get("code_version")
        if old_code and new_code and old_code != new_code:
            print(f"[{self.tag}] warning: {self.path} was made by other code ({old_code}; "
                  f"now {new_code}); it continues with this code.")

    def write_config(self, resolved: Mapping[str, Any]) -> str:
        """Creates the folder and writes ``config.yaml``; returns its text.

        Args:
            resolved: the run's config with everything it resolved (presets, device).
        """
        self.path.mkdir(parents=True, exist_ok=True)
        text = OmegaConf.to_yaml(resolved)
        (self.path / "config.yaml").write_text(text)
        return text

    def reuse(self, root: str | None, config_text: str, *,
              plot: Plot | None = None) -> dict[str, Any] | None:
        """Copies a finished run with the same settings from under ``root``, if there is one.

        Args:
            root: the folder searched (a recipe's ``reuse`` key), or None: never reuse.
            config_text: this run's ``config.yaml`` text, from :meth:`write_config`.
            plot: draws the figure where the copy brought none.

        Returns:
            The copied run's summary, as written here; None when nothing was copied.

        Raises:
            ValueError: when ``root`` is not a folder name (e.g. ``reuse=true``).
        """
        if root is None:
            return None
        if not isinstance(root, str):
            raise ValueError(f"reuse must be a folder to search for finished runs (e.g. "
                             f"reuse=runs/experiments) or null, not {root!r}.")
        source = find_finished_run(root, config_key(config_text), exclude=self.path)
        if source is None:
            return None
        print(f"[{self.tag}] {source} finished with the same settings; copying its results")
        summary = copy_finished_run(source, self.path)
        if plot is not None and not (self.path / "curve.png").exists():
            summary["plot"] = str(plot(self.path))
            write_text_atomic(self.summary_path, json.dumps(summary, indent=2))
        return summary

    def finish(self, summary: dict[str, Any], *, plot: Plot | None = None) -> dict[str, Any]:
        """Draws the figure (with ``plot``), then writes ``summary.json``, which marks the run
        finished; returns the summary (with the figure's path under ``"plot"``)."""
        if plot is not None:
            summary["plot"] = str(plot(self.path))
        write_text_atomic(self.summary_path, json.dumps(summary, indent=2))
        return summary
