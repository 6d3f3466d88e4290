"""Exports the actor of a finished ``recipes/sac.py`` run as a policy checkpoint.

    python experiments/export_policy.py runs/sac_cheetah runs/sac_cheetah/policy.pt

The checkpoint is what ``prior_policy=`` (recipes/pebble.py) and the high-quality-data
ablation (``experiments/ablation_high_quality.yaml``) read. The SAC config is taken from the
run's ``config.yaml`` (its ``resolved_sac``), so the actor is rebuilt exactly as trained
(:func:`sdp_torchrl.data.export_policy`, the transfer recipe's export stage).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from sdp_torchrl.agents import SACConfig
from sdp_torchrl.data import export_policy


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sac_run", type=Path, help="a recipes/sac.py run folder")
    parser.add_argument("out", type=Path, help="the policy checkpoint to write")
    args = parser.parse_args(argv)
    cfg = yaml.safe_load((args.sac_run / "config.yaml").read_text())
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in cfg["resolved_sac"].items()}
    path = export_policy(args.out, args.sac_run, cfg["env_id"], SACConfig(**fields))
    print(f"[export_policy] {cfg['env_id']} actor of {args.sac_run} -> {path}")
    return path


if __name__ == "__main__":
    main()
