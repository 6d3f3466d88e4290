"""SAC oracle: SAC on the true reward, the upper bound of every table in the paper.

Run::

    python recipes/sac.py env_id=dmc:cartpole-swingup scale=cpu seed=0
    python recipes/sac.py env_id=dmc:walker-walk scale=paper wandb.mode=online
    python recipes/sac.py env_id=dmc:walker-walk scale=paper device=cuda

The run is :func:`sdp_torchrl.recipes.run_sac`. Re-running the same command resumes from
``run_dir/checkpoint`` (the env restarts at an episode boundary; the replay buffer,
networks, optimisers, RNG states and step count are restored). The env steps on the CPU;
the networks, the replay buffer and the updates live on ``device`` (``auto``: a GPU where
torch sees one). A checkpoint resumes on any device.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from sdp_torchrl.recipes import register_resolvers
from sdp_torchrl.recipes import run_sac as run

register_resolvers()


@hydra.main(config_path="configs", config_name="sac", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    main()
