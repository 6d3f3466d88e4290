# The SAC oracle (true reward) of the scalar-feedback experiments: the red curves of
# fig:dm_control_scalar_fb (the scalar tables have no SAC column), and the teachers of
# Deep TAMER, whose feedback is a fully trained SAC agent's Q-value (seed 0 of each task:
# experiments/scalar_dmcontrol_deep_tamer.yaml). tab:SAC_env_specific_hyperparams' scalar
# values (cheetah-run: actor/critic lr 1e-4).
#
#   python recipes/sac.py --config-dir experiments --config-name sac_oracle_scalar -m
#   python recipes/sac.py --config-dir experiments --config-name sac_oracle_scalar -m scale=cpu
#   python experiments/report.py scalar_dmcontrol --join scalar_dmcontrol_deep_tamer sac_oracle_scalar
#
# Re-running skips finished runs and resumes crashed ones from their checkpoints.
defaults:
  - sac
  - override hydra/launcher: joblib
  - _self_

scale: paper
experiment: scalar
threads: 1
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/sac/${slug:${env_id}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      env_id: dmc:walker-walk,dmc:cheetah-run,dmc:quadruped-walk
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
