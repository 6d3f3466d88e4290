# Ablation: SDP on high-quality transitions, those of a fully trained policy
# (sec:transition_quality, fig:opt_SDP: Cheetah-run, preferences): SDP fails. Train and
# export the policy first, then pass its checkpoint:
#   python recipes/sac.py env_id=dmc:cheetah-run scale=paper run_dir=runs/sac_cheetah
#   python experiments/export_policy.py runs/sac_cheetah runs/sac_cheetah/policy.pt
#   python recipes/pebble.py --config-dir experiments --config-name ablation_high_quality -m \
#       high_quality_policy=runs/sac_cheetah/policy.pt
# fb.schedule.random_steps (50000) of its transitions are collected once per run
# (run_dir/prior_data).
#
# Runs land in runs/experiments/<name>/<scale>/<variant>/...: one folder per variant.
#
# scale=cpu keeps these tasks (the cpu presets shorten the schedule and the SAC networks,
# not the task); for a short check on 2 CPU cores sweep cartpole instead:
#   python recipes/pebble.py --config-dir experiments --config-name ablation_high_quality -m scale=cpu task=cartpole_preference \
#       high_quality_policy=<a trained cartpole-swingup policy>
# Budget 1000: tab:reward_model_hyperparameters, "Feedback Budgets in Ablations" (Cheetah-run,
# Walker-walk). Walker-walk's 500k steps hold 25 sessions of 20, so at most 500 labels are
# asked there; fb.queries.budget=null takes the main tables' presets instead.
defaults:
  - pebble
  - _self_
  - task: cheetah_preference  # task/*.yaml: env_id and feedback
  - variant: sdp  # variant/*.yaml: the SDP switches of one arm (after _self_, so they win)
  - override hydra/launcher: joblib

scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
# The trained policy checkpoint of the high_quality variant (required for that variant).
high_quality_policy: ???
fb:
  queries:
    budget: 1000
# The arm name experiments/report.py groups and labels runs by.
variant_name: ${hydra:runtime.choices.variant}
run_dir: runs/experiments/${hydra:job.config_name}/${scale}/${hydra:runtime.choices.variant}/${method}/${feedback}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}

hydra:
  launcher:
    n_jobs: ${oc.env:SDP_JOBS,2}
  sweeper:
    params:
      variant: sdp,high_quality,baseline
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
