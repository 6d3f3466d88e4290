env_id: dmc:cartpole-swingup
seed: 1
method: pebble
method_args: {}
feedback: scalar
sdp: true
scale: cpu
device: auto
experiment: scalar
total_steps: 80000
prior_policy: null
fb:
  budget: 200
  sdp_pretrain: null
  sdp_agent_update: null
  pretrain_init: null
  suboptimal_source: null
  relabel_prior: null
  feedback_frequency: 4000
  queries_per_session: null
  segment_length: null
  sampling: null
  candidate_multiplier: null
  random_steps: null
  unsup_steps: null
  unsup_as_suboptimal: null
  reward_epochs: null
  reward_stop_accuracy: null
  reward_lr: null
  reward_batch_size: null
  num_members: null
  hidden_sizes: null
  pretrain_activation: null
  feedback_activation: null
  pretrain_form: null
  pretrain_max_epochs: null
  agent_update_steps: null
  reset_updates: null
  pool_episodes: null
  teacher: null
human:
  participant: anonymous
  host: 127.0.0.1
  port: 8765
  clip_size: 256
  speed: 1.0
  layout: sequential
  practice_pairs: 2
  instructions_file: null
  advice_file: null
  open_browser: false
  token: null
  timeout_s: null
sac:
  hidden_sizes: null
  batch_size: null
  actor_lr: null
  critic_lr: null
  alpha_lr: null
  init_temperature: null
  tau: null
  target_update_freq: null
eval_every: 10000
eval_episodes: 5
threads: 1
plot: true
progress: false
run_dir: runs/experiments/ablation_budget/cpu/budget200/pebble/dmc_cartpole-swingup/sdp/seed1
reuse: runs/experiments
wandb:
  mode: offline
  project: sdp_torchrl
variant_name: budget200
resolved_sac:
  hidden_sizes:
  - 256
  - 256
  batch_size: 128
  actor_lr: 0.0003
  critic_lr: 0.0003
  alpha_lr: 0.0003
  actor_betas:
  - 0.9
  - 0.999
  critic_betas:
  - 0.9
  - 0.999
  alpha_betas:
  - 0.9
  - 0.999
  init_temperature: 0.1
  gamma: 0.99
  tau: 0.005
  actor_update_freq: 1
  target_update_freq: 2
  updates_per_step: 1
  log_std_bounds:
  - -5.0
  - 2.0
  total_steps: 100000
  scale: cpu
  note: 'cpu scale for 2 CPU cores: 2x256 networks (paper 2x256), batch 128 (paper
    512), actor/critic/alpha lr 3e-4 (paper 0.0001/0.0001/0.0001; raised because the
    run is shorter), 100k env steps (paper 500,000). Everything else as the paper.'
resolved_feedback:
  feedback: scalar
  sdp: true
  sdp_pretrain: true
  sdp_agent_update: true
  pretrain_init: pretrain
  suboptimal_source: random
  relabel_prior: true
  budget: 200
  feedback_frequency: 4000
  queries_per_session: 20
  segment_length: 50
  sampling: uniform
  candidate_multiplier: 10
  random_steps: 50000
  unsup_steps: 2000
  unsup_as_suboptimal: true
  reward_epochs: 50
  reward_stop_accuracy: 0.97
  reward_lr: 0.0003
  reward_batch_size: 128
  num_members: 3
  hidden_sizes:
  - 128
  - 128
  - 128
  - 128
  pretrain_activation: tanh
  feedback_activation: leaky_relu
  pretrain_form: per_transition
  pretrain_max_epochs: 50
  agent_update_steps: null
  reset_updates: 100
  pool_episodes: 100
  teacher: oracle
  scale: cpu
  note: 'budget 100 is chosen (the paper gives no scalar budgets); cpu scale: feedback
    every 5000 env steps (paper 20000), 2000 unsupervised exploration steps (paper
    9000), reward model 3x(4x128) as the paper; random steps (the sub-optimal data)
    50000 as the paper; the SAC side follows the cpu SAC preset'
resolved_device: cpu
code_version: 9896158a62ff0bf7788b16a09107fd98dacfde2e
