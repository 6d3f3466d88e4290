# The SAC oracle (true reward) of the preference experiments, on the nine tasks of
# tab:preference_learning_dmcontrol_final_performance and
# tab:preference_learning_metaworld_final_performance. The paper benchmarks against it
# (sec:experiment_setup) but its tables have no SAC rows: the report draws it as a curve.
# tab:SAC_env_specific_hyperparams' preference values (cheetah-run: actor/critic lr 5e-5).
#
#   python recipes/sac.py --config-dir experiments --config-name sac_oracle_preference -m
#   python recipes/sac.py --config-dir experiments --config-name sac_oracle_preference -m scale=cpu
#   python experiments/report.py preference_dmcontrol --join sac_oracle_preference
#   python experiments/report.py preference_metaworld --join sac_oracle_preference
#
# Re-running skips finished runs and resumes crashed ones from their checkpoints.
defaults:
  - sac
  - override hydra/launcher: joblib
  - _self_

scale: paper
experiment: preference
threads: 1
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/sac/${slug:${env_id}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      env_id: dmc:walker-walk,dmc:cheetah-run,dmc:quadruped-walk,dmc:cartpole-swingup,metaworld:hammer,metaworld:door-unlock,metaworld:door-lock,metaworld:drawer-open,metaworld:window-open
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
