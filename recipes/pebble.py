"""PEBBLE and R-PEBBLE, with or without SDP (the paper's Algorithm 1, then PEBBLE).

Run::

    python recipes/pebble.py env_id=dmc:cartpole-swingup sdp=true scale=cpu
    python recipes/pebble.py env_id=dmc:walker-walk feedback=scalar sdp=false scale=paper
    python recipes/pebble.py method=rune sdp=true     # or recipes/rune.py sdp=true
    python recipes/pebble.py scale=paper device=cuda  # the paper's sizes, on a GPU

``method=`` swaps in RUNE, SURF, MRN or Deep TAMER (``sdp_torchrl.methods``): the loop and
every phase stay the same; each method overrides only what it adds.

The run (:func:`sdp_torchrl.recipes.run_pebble`) reads like the algorithm: random steps
(the sub-optimal data), unsupervised exploration, SDP's reward pre-training and agent
update phase, then feedback sessions (select queries, ask the teacher, persist, train the
reward model, relabel the buffer) between SAC updates. Re-running the same command resumes
from ``run_dir/checkpoint`` and skips a finished run.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from sdp_torchrl.recipes import register_resolvers
from sdp_torchrl.recipes import run_pebble as run

register_resolvers()


@hydra.main(config_path="configs", config_name="pebble", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
