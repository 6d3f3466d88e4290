"""The usage page's human-teacher commands, as written, parse and compose."""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser

from sdp_torchrl.human import StudyPlan
from sdp_torchrl.human.offline import _parser

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "recipes" / "configs"


def human_section() -> str:
    text = (ROOT / "docs" / "usage.md").read_text()
    start = text.index("## Human teachers")
    return text[start:text.index("\n## ", start + 1)]


def commands() -> list[list[str]]:
    """Every command of the section's bash blocks, split as a shell would."""
    out = []
    for block in re.findall(r"```bash\n(.*?)```", human_section(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            if line.strip():
                out.append(shlex.split(line, comments=True))
    return out


def inline_overrides() -> list[str]:
    """The section's inline code that is a whole Hydra override (``key=value``)."""
    spans = [shlex.split(span)[0] for span in re.findall(r"`([^`\n]+)`", human_section())
             if re.fullmatch(r"'?[a-z_.]+=\S+", span)]
    return [span for span in spans if not span.endswith("=")]


@pytest.fixture(scope="module")
def human_study():
    sys.path.insert(0, str(ROOT / "recipes"))
    try:
        import human_study
    finally:
        sys.path.remove(str(ROOT / "recipes"))
    return human_study


def test_the_section_has_the_commands_this_test_checks():
    scripts = [c[1] if c[1] != "-m" else c[2] for c in commands()]
    assert scripts.count("recipes/human_study.py") == 2 and "recipes/pebble.py" in scripts
    assert scripts.count("sdp_torchrl.human.offline") == 4
    assert "human.layout=side_by_side" in inline_overrides()


def test_every_recipe_command_composes(human_study, tmp_path):
    for command in commands():
        if command[1] == "-m":
            continue
        script, args = Path(command[1]).stem, command[2:]
        name = {"pebble": "pebble", "human_study": "human_study"}[script]
        if args[:1] == ["--config-name"]:
            name, args = args[1], args[2:]
        with initialize_config_dir(str(CONFIGS), version_base="1.3"):
            cfg = compose(name, overrides=args)
        if script == "human_study":
            # The study's overrides reach both runs' pebble configs.
            plan = StudyPlan.new(cfg.participant, cfg.env_id, seed=cfg.seed)
            for run_name, _ in plan.runs():
                human_study.compose_run(plan.overrides(run_name, tmp_path, list(cfg.overrides)))


def test_every_offline_command_parses():
    for command in commands():
        if command[1] == "-m":
            assert command[2] == "sdp_torchrl.human.offline"
            _parser().parse_args(command[3:])


def test_every_inline_override_parses():
    parser = OverridesParser.create()
    for override in inline_overrides():
        parser.parse_override(override)
