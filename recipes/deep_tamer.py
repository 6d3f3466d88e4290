"""Deep TAMER, as the paper adapts it, with or without SDP: ``recipes/pebble.py`` with ``method=deep_tamer``.

Per state-action scalar feedback from a trained SAC agent's Q-value, a regression reward model, and an actor that maximises r̂(s, a) directly (γ = 0).

Run::

    python recipes/deep_tamer.py sdp=true scale=cpu

The teacher is the Q-value of a fully trained SAC agent; train it first with the oracle
recipe, whose run folder is the default ``method_args.teacher_checkpoint``::

    python recipes/sac.py env_id=dmc:cartpole-swingup
    python recipes/deep_tamer.py env_id=dmc:cartpole-swingup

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


@hydra.main(config_path="configs", config_name="deep_tamer", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
