# The Deep TAMER column of tab:scalar_feedback_dmc_final_performance and
# tab:scalar_feedback_dmc_auc (and its yellow curves in fig:dm_control_scalar_fb): Deep
# TAMER without SDP, as the paper ran it, on the three tasks of the scalar tables, 5 seeds.
# Its teacher is the Q-value of a fully trained SAC agent: seed 0 of the oracle grid, so run
# that first.
#
#   python recipes/sac.py --config-dir experiments --config-name sac_oracle_scalar -m
#   python recipes/pebble.py --config-dir experiments --config-name scalar_dmcontrol_deep_tamer -m
#   python experiments/report.py scalar_dmcontrol --join scalar_dmcontrol_deep_tamer sac_oracle_scalar
#
# The same with scale=cpu (the teacher is then the cpu oracle). The report compares Deep
# TAMER against SDP + R-PEBBLE of experiments/scalar_dmcontrol.yaml, as the tables do.
defaults:
  - deep_tamer
  - override hydra/launcher: joblib
  - _self_

scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
method_args:
  teacher_checkpoint: runs/experiments/sac_oracle_scalar/${scale}/sac/${slug:${env_id}}/seed0
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/${method}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      env_id: dmc:walker-walk,dmc:cheetah-run,dmc:quadruped-walk
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
