"""Helpers to load a recipe module and compose its Hydra config in-process."""

from __future__ import annotations

import importlib.util
from dataclasses import fields, is_dataclass
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

RECIPES = Path(__file__).resolve().parents[2] / "recipes"


def load_recipe(name: str):
    spec = importlib.util.spec_from_file_location(f"recipe_{name}", RECIPES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compose_config(config_name: str, overrides: list[str]):
    with initialize_config_dir(config_dir=str(RECIPES / "configs"), version_base="1.3"):
        return compose(config_name=config_name, overrides=overrides)


@pytest.fixture
def recipe_loader():
    return load_recipe, compose_config


def assert_fields_of(config, section: dict, path: str) -> None:
    """Every key of a YAML ``section`` names a field of the dataclass ``config``; nested
    sections (the ``fb`` groups) are checked against the group's own fields."""
    known = {f.name for f in fields(config)}
    assert set(section) <= known, f"{path} has keys no config field reads: {set(section) - known}"
    for key, value in section.items():
        if isinstance(value, dict):
            group = getattr(config, key)
            assert is_dataclass(group), f"{path}.{key} is a mapping but no config group"
            assert_fields_of(group, value, f"{path}.{key}")
