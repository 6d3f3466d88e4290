"""Small helpers shared by the recipes."""

from __future__ import annotations

import re

from omegaconf import OmegaConf


def slug(text: str) -> str:
    """A file-name-safe form of ``text``: ``"dmc:walker-walk"`` -> ``"dmc_walker-walk"``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text))


def register_resolvers() -> None:
    """Registers the OmegaConf resolvers the recipes' YAML uses (``${slug:...}``)."""
    if not OmegaConf.has_resolver("slug"):
        OmegaConf.register_new_resolver("slug", slug)
