"""Helpers to load a recipe module and compose its Hydra config in-process."""

from __future__ import annotations

import importlib.util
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
