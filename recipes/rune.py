"""RUNE (Liang et al., 2022), with or without SDP: ``recipes/pebble.py`` with ``method=rune``.

PEBBLE whose critic target adds β_t·(ensemble std of r̂): reward uncertainty as an exploration bonus.

Run::

    python recipes/rune.py sdp=true scale=cpu

Every option of ``recipes/configs/pebble.yaml`` applies; ``+method_args.<name>=<value>`` sets the
method's own options (``sdp_torchrl.methods``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pebble import run  # noqa: E402


@hydra.main(config_path="configs", config_name="rune", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
