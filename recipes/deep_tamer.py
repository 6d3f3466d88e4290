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

import hydra
from omegaconf import DictConfig

from sdp_torchrl.recipes import register_resolvers
from sdp_torchrl.recipes import run_pebble as run

register_resolvers()


@hydra.main(config_path="configs", config_name="deep_tamer", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
