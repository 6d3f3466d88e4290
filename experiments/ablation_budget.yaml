# Ablation: the feedback budget. The text says 60, 100 and 200 labels; the ablation table
# says 1000. The text's values are used here (the conflict is noted in docs/results.md).
# The paper ran it on walker-walk with SDP + R-PEBBLE; the cpu scale keeps that task.
#
#   python recipes/pebble.py --config-dir experiments --config-name ablation_budget -m
#   python experiments/report.py ablation_budget
defaults:
  - pebble
  - override hydra/launcher: joblib
  - _self_

feedback: scalar
env_id: dmc:walker-walk
scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
# The arm name experiments/report.py groups and labels runs by.
variant_name: budget${fb.queries.budget}
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/budget${fb.queries.budget}/${method}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      fb.queries.budget: 60,100,200
      sdp: true,false
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
