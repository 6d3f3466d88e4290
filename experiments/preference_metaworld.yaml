# tab:preference_learning_metaworld_final_performance (success rate in %) and
# tab:preference_learning_metaworld_auc; the Meta-World half of fig:preference_learning_exp:
# PEBBLE, RUNE, SURF and MRN, each with and without SDP, on the five Meta-World tasks, 5 seeds.
# Each task's schedule is its feedback_preset (budget, frequency, queries per session,
# disagreement sampling, epochs: tab:reward_model_hyperparameters).
#
#   python recipes/pebble.py --config-dir experiments --config-name preference_metaworld -m
#   python recipes/pebble.py --config-dir experiments --config-name preference_metaworld -m scale=cpu
#   python experiments/report.py preference_metaworld --join sac_oracle_preference
#
# --join adds the SAC oracle's curves (experiments/sac_oracle_preference.yaml); the tables
# have no SAC rows. For a short check on 2 CPU cores run one task and arm pair:
#   python recipes/pebble.py --config-dir experiments --config-name preference_metaworld -m \
#       scale=cpu method=pebble env_id=metaworld:window-open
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
      env_id: metaworld:hammer,metaworld:door-unlock,metaworld:door-lock,metaworld:drawer-open,metaworld:window-open
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
