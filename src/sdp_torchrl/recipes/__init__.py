"""What the Hydra scripts of ``recipes/`` share: the resolvers their YAML uses, the fields a
config section sets, and the printed preset notes."""

from sdp_torchrl.recipes._config import (
    print_config_notes,
    register_resolvers,
    sdp_name,
    set_fields,
    slug,
)

__all__ = [
    "print_config_notes",
    "register_resolvers",
    "sdp_name",
    "set_fields",
    "slug",
]
