"""The recipes' runs and what their Hydra configs need.

``recipes/pebble.py`` (and every method recipe built on its config) runs
:func:`run_pebble`; ``recipes/sac.py`` runs :func:`run_sac`, which the transfer recipe also
uses for its prior-task policy. The scripts stay thin Hydra entry points, so a recipe is
reused by importing it from here, never by loading another script. Besides: the resolvers
the YAML uses, composing a config in-process, the overridden fields of a section, a study
file and the studies it is written on (:func:`study_chain`, :func:`study_overrides`,
:func:`merged_grid_overrides`, :func:`merge_overrides`), and the printed preset notes. Grids
of runs go through Hydra's multirun (``experiments/``), studies of grids through
``experiments/study.py``.
"""

from sdp_torchrl.recipes._config import (
    compose_config,
    print_config_notes,
    register_resolvers,
    resolved_config,
    sdp_name,
    set_fields,
    slug,
)
from sdp_torchrl.recipes._pebble import (
    human_teacher_config,
    make_human_teacher,
    make_prior_data,
    resolve_pebble_config,
    run_pebble,
)
from sdp_torchrl.recipes._sac import run_sac
from sdp_torchrl.recipes._studies import (
    merge_overrides,
    merged_grid_overrides,
    study_chain,
    study_overrides,
)

__all__ = [
    "compose_config",
    "human_teacher_config",
    "make_human_teacher",
    "make_prior_data",
    "merge_overrides",
    "merged_grid_overrides",
    "print_config_notes",
    "register_resolvers",
    "resolve_pebble_config",
    "resolved_config",
    "run_pebble",
    "run_sac",
    "sdp_name",
    "set_fields",
    "slug",
    "study_chain",
    "study_overrides",
]
