# Transfer experiment (sec:Transfer_exp): SDP + PEBBLE (or PEBBLE) on a target task, with the
# sub-optimal data taken from a partially trained SAC policy on a prior task of the same robot.
# Every key is read by recipes/transfer.py; tests/recipes/test_transfer_recipe.py checks that.
# walker | quadruped | drawer: which of the paper's three prior -> target pairs to run.
pair: walker
# The three pairs. prior_steps and paper_prior_score are the paper's (sec:training_details);
# prior_random_steps is chosen (the paper does not say; walker-stand's 5000-step run would
# otherwise be all random steps, so it starts learning after 1000).
pairs:
  walker:
    prior_env_id: dmc:walker-stand
    target_env_id: dmc:walker-walk
    prior_steps: 5000
    prior_random_steps: 1000
    paper_prior_score: 194     # average final return
  quadruped:
    prior_env_id: dmc:quadruped-walk
    target_env_id: dmc:quadruped-run
    prior_steps: 100000
    prior_random_steps: 5000
    paper_prior_score: 184     # average final return
  drawer:
    prior_env_id: metaworld:drawer-open
    target_env_id: metaworld:door-open
    prior_steps: 50000
    prior_random_steps: 5000
    paper_prior_score: 14      # final success rate in %
seed: 0
# D_sub of the target run: prior | target. prior: the partial policy's transitions on the
# prior task (the paper's transfer arm); target: random-policy steps on the target task
# instead, stages 1-3 skipped (fig:transfer_exp's "SDP with target task data" curve).
data: prior
# Transitions in D_sub (paper: 50000): the partial policy's (data=prior) or the target's
# random steps (data=target).
num_transitions: 50000
# SDP + PEBBLE (true) or the PEBBLE baseline, which gets the same prior data as seed steps.
sdp: true
# paper: the paper's tables (GPU). cpu: the cpu presets (their notes say how).
scale: cpu
# Where the networks, buffers and updates of all stages run: auto (a GPU where torch sees
# one, else the CPU) | cpu | cuda | cuda:<index>. Envs always step on the CPU.
device: auto
# Overrides of single SACConfig fields of the prior-task SAC; null keeps the preset's value.
prior_sac:
  hidden_sizes: null
  batch_size: null
  actor_lr: null
  critic_lr: null
# Overrides of single SACConfig fields of the target run; null keeps the preset's value.
sac:
  hidden_sizes: null
  batch_size: null
  actor_lr: null
  critic_lr: null
# Overrides of single FeedbackConfig fields of the target run, by group (e.g.
# fb.queries.budget=100); null keeps the preset's value. The random steps are num_transitions.
fb:
  sdp:
    pretrain_max_epochs: null
  reward_model:
    num_members: null
    hidden_sizes: null
    max_epochs: null
  queries:
    budget: null
    per_session: null
  schedule:
    unsup_steps: null
    learning_steps: null  # the target run's length: env steps after its random steps and exploration
    feedback_frequency: null
    agent_update_steps: null
    reset_updates: null
eval_every: 10000
eval_episodes: 10
# torch threads; null leaves torch's default.
threads: null
progress: true
# Stages write prior_sac/, prior_policy.pt, prior_data/ (data=prior; see prior_dir) and
# target/ here; each is skipped when its output exists, so re-running the same command resumes.
run_dir: runs/transfer/${pair}/${data}_data/${sdp_name:${sdp}}/seed${seed}
# Where stages 1-3 write prior_sac/, prior_policy.pt and prior_data/; null: run_dir. Arms of
# one seed naming one folder share the prior policy and its data (the first trains it, the
# others wait for it); a folder made with other settings (seed, scale, pair, ...) is refused.
prior_dir: null
wandb:
  mode: offline   # offline | online | disabled
  project: sdp_torchrl

hydra:
  run:
    dir: ${run_dir}
  job:
    chdir: false
