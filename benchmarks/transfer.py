"""Transfer experiment: PEBBLE vs SDP + PEBBLE with prior-task data (``sec:Transfer_exp``).

    python benchmarks/transfer.py --pairs walker quadruped drawer --seeds 0 1 2 3 4 --jobs 2
    python benchmarks/transfer.py --pairs walker --seeds 0 --extra total_steps=2000   # smoke

Each arm of each pair is ``recipes/transfer.py`` in its own process. Three arms, as in
``fig:transfer_exp``: SDP + PEBBLE with the prior task's data, PEBBLE given the same data as
seed steps (the paper's fairness rule), and SDP + PEBBLE with random-policy data of the
target task (``data=target``). The two prior-data arms of a seed share one ``prior_dir``:
the first to start trains the partial SAC policy on the prior task and collects 50 000 of
its transitions, the other waits and reads them, so the comparison is paired.

Results go to ``results/transfer/<scale>/<pair>/<arm>_seed<k>.json`` (curve, final score,
AUC, exact command) as each run finishes, and re-running skips finished runs. The report
``results/transfer/<scale>/<pair>.md`` tests each SDP arm against PEBBLE, and
``<pair>_target_vs_prior.md`` SDP with target-task data against SDP with prior-task data,
which the paper calls comparable (read the two-sided p). The paper gives the transfer
results only as a figure, so the reports have no paper column.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sdp_torchrl.analysis import results_report
from sdp_torchrl.recipes import run_recipe_process

# Every run is a recipe in its own process, so this one builds no env: nothing here needs
# the metaworld package, which benchmarks/metaworld.py would shadow.
ROOT = Path(__file__).resolve().parents[1]

PAIRS = {"walker": "dmc:walker-stand -> dmc:walker-walk",
         "quadruped": "dmc:quadruped-walk -> dmc:quadruped-run",
         "drawer": "metaworld:drawer-open -> metaworld:door-open"}
# arm -> its overrides; the first is the baseline every other arm is tested against.
ARMS = {"pebble": ["sdp=false"], "sdp+pebble": ["sdp=true"],
        "sdp+pebble-target-data": ["sdp=true", "data=target"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pairs", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--scale", default="cpu", choices=["cpu", "paper"])
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (one core each)")
    parser.add_argument("--extra", nargs="*", default=[], help="more Hydra overrides")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "transfer")
    args = parser.parse_args()
    runs_root = ROOT / "runs" / "benchmarks" / "transfer" / args.scale
    jobs = []
    for pair in args.pairs:  # seed-major: a stopped benchmark leaves whole seeds
        for seed in args.seeds:
            for arm, arm_overrides in ARMS.items():
                prior_dir = runs_root / pair / "prior" / f"seed{seed}"
                overrides = [f"pair={pair}", *arm_overrides, f"scale={args.scale}",
                             f"seed={seed}", f"prior_dir={prior_dir}", *args.extra]
                result = args.out / args.scale / pair / f"{arm}_seed{seed}.json"
                jobs.append((pair, arm, overrides, runs_root / pair / arm / f"seed{seed}", result))
    with ThreadPoolExecutor(args.jobs) as pool:
        done = list(pool.map(lambda j: (j[0], j[1], run_recipe_process(
            ROOT / "recipes" / "transfer.py", *j[2:], root=ROOT)), jobs))
    for pair in args.pairs:
        by_arm = {arm: [r for p, a, r in done if p == pair and a == arm] for arm in ARMS}
        metric = "success rate (%)" if pair == "drawer" else "return"
        text = results_report(f"Transfer {PAIRS[pair]}, {args.scale} preset", by_arm,
                              args.out / args.scale / f"{pair}.md", None, metric)
        print(text)
        # The paper's second claim: target-task data and prior-task data do comparably.
        prior, target = by_arm["sdp+pebble"], by_arm["sdp+pebble-target-data"]
        print(results_report(f"Transfer {PAIRS[pair]}, {args.scale} preset: SDP with "
                             "target-task data vs prior-task data",
                             {"sdp+pebble": prior, "sdp+pebble-target-data": target},
                             args.out / args.scale / f"{pair}_target_vs_prior.md", None, metric))


if __name__ == "__main__":
    main()
