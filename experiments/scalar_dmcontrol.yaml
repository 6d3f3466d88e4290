# The scalar-feedback tables: R-PEBBLE with and without SDP, and Deep TAMER, on the
# DMControl tasks, 5 seeds. Deep TAMER's teacher is a trained SAC agent per task (run
# `python recipes/sac.py env_id=<task> experiment=scalar` first; see recipes/deep_tamer.py).
#
#   python recipes/pebble.py --config-dir experiments --config-name scalar_dmcontrol -m
#   python experiments/report.py scalar_dmcontrol
defaults:
  - pebble
  - override hydra/launcher: joblib
  - _self_

feedback: scalar
scale: paper
threads: 1
progress: false
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/${method}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      method: pebble
      sdp: true,false
      env_id: dmc:walker-walk,dmc:cheetah-run,dmc:quadruped-walk,dmc:cartpole-swingup
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra:job.config_name}/hydra
