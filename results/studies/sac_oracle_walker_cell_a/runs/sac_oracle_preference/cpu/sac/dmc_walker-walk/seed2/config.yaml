env_id: dmc:walker-walk
seed: 2
scale: cpu
device: auto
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
  actor_scale: null
  critic_loss: smooth_l1
  activation: tanh
total_steps: 150000
random_steps: 50000
frames_per_batch: null
eval_every: 10000
eval_episodes: 5
video: false
video_size: 128
video_frames: null
checkpoint_every: 10000
buffer_capacity: null
log_every: 1000
threads: 1
resume: true
run_dir: runs/studies/sac_oracle_walker_cell_a/sac_oracle_preference/cpu/sac/dmc_walker-walk/seed2
wandb:
  mode: offline
  project: sdp_torchrl
resolved_sac:
  hidden_sizes:
  - 256
  - 256
  batch_size: 256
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
  target_update_freq: 1
  updates_per_step: 1
  log_std_bounds:
  - -5.0
  - 2.0
  actor_scale: biased_softplus
  critic_loss: smooth_l1
  activation: tanh
  frames_per_batch: 1000
  total_steps: 100000
  scale: cpu
  note: 'cpu scale for 2 CPU cores: 2x256 networks (paper 2x1024), batch 256 (paper
    1024), actor/critic/alpha lr 0.0003/0.0003/0.0003 (paper 0.0005/0.0005/0.0001;
    raised because the run is shorter), 100000 env steps for SAC alone (paper 500000;
    a feedback run''s learning window is fb.schedule.learning_steps); and, as the
    loop that showed SDP''s effect at this scale (docs/results.md): block collection
    (1000 env steps with the current policy, then 1000 updates; paper: an update after
    every step), the target critics moved every 1 update(s) (paper: every 2nd), and
    TorchRL''s biased-softplus std (actor_scale=biased_softplus, initial std 1; paper:
    log-std tanh-bounded to [-5, 2]). Everything else as the paper.'
resolved_device: cpu
code_version: tree-22bd2624f318
code_commit: e7232f54a1446d7751d3119b54fc8b39916ab98d
