"""A study file and the study files it is written on (``base:``), and the rule that merges
their overrides: what ``experiments/study.py`` runs and ``recipes/demo.py --cell`` reads."""

from __future__ import annotations

from pathlib import Path

import yaml


def merge_overrides(base: tuple[str, ...] | list[str], changed: list[str]) -> tuple[str, ...]:
    """Hydra overrides ``base`` with each of ``changed`` in place of the one that sets the
    same key, and the changed keys ``base`` does not set after them: how a study written
    on a base study (``base:`` and its ``overrides``) gets its settings.

    >>> merge_overrides(["scale=cpu", "sac.activation=tanh"], ["sac.activation=relu", "sdp=false"])
    ('scale=cpu', 'sac.activation=relu', 'sdp=false')
    """
    new = {option.split("=", 1)[0]: option for option in changed}
    kept = [new.pop(option.split("=", 1)[0], option) for option in base]
    return (*kept, *new.values())


def study_chain(name: str, studies: Path) -> list[tuple[Path, dict]]:
    """``<studies>/<name>.yaml`` and the studies it is written on, each as ``(path, raw
    yaml)``: the study first, then its base, that study's base and so on, ending with the
    one that has its own grids.

    Raises:
        ValueError: naming the file and the fix, for a study or a base that does not exist,
            or bases that lead back to a study of the chain.
    """
    chain: list[tuple[Path, dict]] = []
    while True:
        path = Path(studies) / f"{name}.yaml"
        if not path.exists():
            known = sorted(p.stem for p in Path(studies).glob("*.yaml"))
            where = f"{chain[-1][0]}: base {name!r} is not a study" if chain else f"No study {name!r}"
            raise ValueError(f"{where}: {studies} holds {known}.")
        raw = yaml.safe_load(path.read_text()) or {}
        chain.append((path, raw))
        if "base" not in raw:
            return chain
        name = str(raw["base"])
        names = [p.stem for p, _ in chain]
        if name in names:
            raise ValueError(f"{path}: base {name!r} closes a circle of bases "
                             f"({' -> '.join((*names, name))}); a base must lead to a study "
                             "with its own grids.")


def merged_grid_overrides(chain: list[tuple[Path, dict]]) -> tuple[tuple[str, ...], ...]:
    """Every grid's overrides of the study a :func:`study_chain` starts with: the last
    study's grids, each base's changes merged in from the bottom up (:func:`merge_overrides`).

    Raises:
        ValueError: for a chain whose last study has no grids.
    """
    path, root = chain[-1]
    if not root.get("grids"):
        raise ValueError(f"{path}: a study needs at least one grid under `grids`.")
    grids = [tuple(str(o) for o in grid.get("overrides") or ()) for grid in root["grids"]]
    for _, raw in reversed(chain[:-1]):
        changed = [str(o) for o in raw.get("overrides") or ()]
        grids = [merge_overrides(grid, changed) for grid in grids]
    return tuple(grids)


def study_overrides(name: str, studies: Path) -> tuple[str, ...]:
    """The overrides of study ``name``'s first grid, its bases' changes merged in.

    Raises:
        ValueError: as :func:`study_chain` and :func:`merged_grid_overrides` do.
    """
    return merged_grid_overrides(study_chain(name, studies))[0]
