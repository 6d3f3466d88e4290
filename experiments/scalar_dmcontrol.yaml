# tab:scalar_feedback_dmc_final_performance and tab:scalar_feedback_dmc_auc (and
# fig:dm_control_scalar_fb): R-PEBBLE with and without SDP on the DMControl tasks, 5 seeds.
# The tables' tasks are walker-walk, cheetah-run and quadruped-walk; cartpole-swingup is an
# extra row, the cheapest on a cpu. The Deep TAMER column and the SAC curves are grids of
# their own (experiments/scalar_dmcontrol_deep_tamer.yaml, sac_oracle_scalar.yaml), joined
# into this report:
#
#   python recipes/pebble.py --config-dir experiments --config-name scalar_dmcontrol -m
#   python recipes/pebble.py --config-dir experiments --config-name scalar_dmcontrol -m scale=cpu
#   python experiments/report.py scalar_dmcontrol --join scalar_dmcontrol_deep_tamer sac_oracle_scalar
defaults:
  - pebble
  - override hydra/launcher: joblib
  - _self_

feedback: scalar
scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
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
    dir: runs/experiments/${hydra.job.config_name}/hydra
