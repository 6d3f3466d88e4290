"""MRN (Liu et al., 2022), with or without SDP: ``recipes/pebble.py`` with ``method=mrn``.

PEBBLE whose reward model also learns from how well a one-step-updated critic explains the preferences (a meta step every meta_steps env steps).

Run::

    python recipes/mrn.py sdp=true scale=cpu

Every option of ``recipes/configs/pebble.yaml`` applies; ``+method_args.<name>=<value>`` sets the
method's own options (``sdp_torchrl.methods``).
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from sdp_torchrl.recipes import register_resolvers
from sdp_torchrl.recipes import run_pebble as run

register_resolvers()


@hydra.main(config_path="configs", config_name="mrn", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
