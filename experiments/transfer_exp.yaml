# fig:transfer_exp (sec:Transfer_exp): SDP + PEBBLE with sub-optimal data from a prior task
# of the same robot (walker-stand -> walker-walk, quadruped-walk -> quadruped-run,
# drawer-open -> door-open), against PEBBLE given the same data as seed steps and against
# SDP + PEBBLE with random-policy data of the target task itself; 5 seeds. Each run is
# recipes/transfer.py: the prior-data arms train one partial SAC policy per seed on the prior
# task (sec:training_details' step counts), collect 50000 of its transitions and run the target;
# the target-data arm (data=target) skips those stages. Every arm uses the target's transfer
# schedule (feedback_preset(..., transfer=True); its budgets are chosen, the note says so).
#
#   python recipes/transfer.py --config-dir experiments --config-name transfer_exp -m
#   python recipes/transfer.py --config-dir experiments --config-name transfer_exp -m scale=cpu
#   python experiments/report.py transfer_exp
#
# The paper shows curves only; the report's rows are SDP (prior-task data) against PEBBLE,
# and against SDP (target-task data), where "comparable" is the claim: read the two-sided p.
# For a short check on 2 CPU cores sweep the walker pair only (its prior policy trains for
# 5000 steps): ... -m scale=cpu pair=walker
defaults:
  - transfer
  - _self_
  - variant: prior_task  # variant/*.yaml: baseline (PEBBLE), prior_task, target_task
  - override hydra/launcher: joblib

scale: paper
threads: 1
progress: false
# The arm name experiments/report.py groups and labels runs by.
variant_name: ${hydra:runtime.choices.variant}
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/${hydra:runtime.choices.variant}/${pair}/seed${seed}
# The PEBBLE and SDP (prior-task data) arms of a seed share one prior policy and its data,
# so the comparison is paired. Outside the grid's folder: the report reads only the arms.
prior_dir: runs/experiments/${hydra:job.config_name}_priors/${scale}/${pair}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      pair: walker,quadruped,drawer
      variant: baseline,prior_task,target_task
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
