"""Exports the actor of a finished ``recipes/sac.py`` run as a policy checkpoint.

    python experiments/export_policy.py runs/sac_cheetah runs/sac_cheetah/policy.pt

The checkpoint is what ``prior_policy=`` (recipes/pebble.py) and the high-quality-data
ablation (``experiments/ablation_high_quality.yaml``) read. The SAC config is taken from the
run's ``config.yaml`` (its ``resolved_sac``), so the actor is rebuilt exactly as trained.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sdp_torchrl.agents import SACConfig  # noqa: E402


def _transfer_recipe():
    # The transfer recipe's export stage does exactly this; reuse it rather than copy it.
    spec = importlib.util.spec_from_file_location("recipe_transfer",
                                                  ROOT / "recipes" / "transfer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sac_run", type=Path, help="a recipes/sac.py run folder")
    parser.add_argument("out", type=Path, help="the policy checkpoint to write")
    args = parser.parse_args(argv)
    cfg = yaml.safe_load((args.sac_run / "config.yaml").read_text())
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in cfg["resolved_sac"].items()}
    path = _transfer_recipe().export_policy(SACConfig(**fields), cfg["env_id"], args.sac_run,
                                            args.out)
    print(f"[export_policy] {cfg['env_id']} actor of {args.sac_run} -> {path}")
    return path


if __name__ == "__main__":
    main()
