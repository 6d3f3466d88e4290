# Ablation: pre-training on N(0, 1) "fake" inputs (sec:fake_input_study: Walker-walk,
# fig:extra_method_ablation_and_fake_input_ablation_walker_walk left, feedback not stated,
# scalar chosen; Cheetah-run preferences, fig:cheetah_run_fake_input_ablation). The agent
# buffer keeps the true random data, as the paper did.
#
#   python recipes/pebble.py --config-dir experiments --config-name ablation_fake_inputs -m
# Runs land in runs/experiments/<name>/<scale>/<variant>/...: one folder per variant.
#
# scale=cpu keeps these tasks (the cpu presets shorten the schedule and the SAC networks,
# not the task); for a short check on 2 CPU cores sweep cartpole instead:
#   python recipes/pebble.py --config-dir experiments --config-name ablation_fake_inputs -m scale=cpu task=cartpole_scalar
# Budget 1000: tab:reward_model_hyperparameters, "Feedback Budgets in Ablations" (Cheetah-run,
# Walker-walk). Walker-walk's 500k steps hold 25 sessions of 20, so at most 500 labels are
# asked there; fb.queries.budget=null takes the main tables' presets instead.
defaults:
  - pebble
  - _self_
  - task: walker_scalar  # task/*.yaml: env_id and feedback
  - variant: sdp  # variant/*.yaml: the SDP switches of one arm (after _self_, so they win)
  - override hydra/launcher: joblib

scale: paper
threads: 1
progress: false
# Arms this grid shares with another (at the same settings) run once: see recipes/configs/pebble.yaml.
reuse: runs/experiments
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
      task: walker_scalar,cheetah_preference
      variant: sdp,fake_inputs,baseline
      seed: range(5)
  sweep:
    dir: runs/experiments/${hydra.job.config_name}/hydra
