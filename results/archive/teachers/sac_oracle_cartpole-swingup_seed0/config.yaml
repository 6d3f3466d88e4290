env_id: dmc:cartpole-swingup
seed: 0
scale: cpu
experiment: preference
sac:
  hidden_sizes: null
  batch_size: null
  actor_lr: null
  critic_lr: null
  alpha_lr: null
  actor_betas: null
  critic_betas: null
  alpha_betas: null
  init_temperature: null
  gamma: null
  tau: null
  actor_update_freq: null
  target_update_freq: null
  updates_per_step: null
  log_std_bounds: null
total_steps: 100000
random_steps: 5000
frames_per_batch: 1
eval_every: 10000
eval_episodes: 10
video: false
video_size: 128
video_frames: null
checkpoint_every: 10000
buffer_capacity: null
log_every: 1000
threads: 1
resume: true
run_dir: runs/benchmarks/sac_oracle/dmc_cartpole-swingup/seed0
wandb:
  mode: disabled
  project: sdp_torchrl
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
