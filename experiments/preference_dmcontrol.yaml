# tab:preference_learning_dmcontrol_final_performance (and its AUC table): PEBBLE, RUNE,
# SURF and MRN, each with and without SDP, on the four DMControl preference tasks, 5 seeds.
#
#   python recipes/pebble.py --config-dir experiments --config-name preference_dmcontrol -m
#   python recipes/pebble.py --config-dir experiments --config-name preference_dmcontrol -m scale=cpu
#   python experiments/report.py preference_dmcontrol --join sac_oracle_preference
#
# The DMControl half of fig:preference_learning_exp (the report's AUC bars). --join adds
# the SAC oracle's curves (experiments/sac_oracle_preference.yaml); the tables have no SAC rows.
#
# Re-running skips finished runs (their summary.json) and resumes crashed ones from their
# checkpoints. hydra/launcher=submitit_slurm sends the same grid to a SLURM cluster.
defaults:
  - pebble
  - override hydra/launcher: joblib
  - _self_

scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/${method}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}

hydra:
  launcher:
    # One process per run, one torch thread each; size it to the machine's cores.
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      method: pebble,rune,surf,mrn
      sdp: true,false
      env_id: dmc:walker-walk,dmc:cheetah-run,dmc:quadruped-walk,dmc:cartpole-swingup
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
