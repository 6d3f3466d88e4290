# SAC oracle: learns from the environment's TRUE reward (the paper's upper bound).
# Every key here is read by recipes/sac.py (sdp_torchrl.recipes.run_sac); tests/recipes/test_sac_recipe.py checks that.
env_id: dmc:cartpole-swingup
seed: 0
# paper: the paper's SAC tables exactly (GPU). cpu: scaled down for 2 CPU cores; the
# preset's note, printed at start and stored in config.yaml, says how.
scale: cpu
# Where the networks, the replay buffer and the updates run: auto (a GPU where torch sees
# one, else the CPU) | cpu | cuda | cuda:<index>. The env always steps on the CPU.
# scale=paper needs a GPU in practice; device=cuda without one fails at start.
device: auto
# Which of the paper's SAC tables to follow: preference | scalar | human.
experiment: preference
# Overrides of single SACConfig fields (sdp_torchrl.agents.SACConfig documents each);
# null keeps the preset's value. E.g. sac.batch_size=128 sac.hidden_sizes=[64,64].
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
  critic_loss: null        # l2 (paper) | smooth_l1 (TorchRL SACLoss's default)
  activation: null         # relu (paper) | tanh (TorchRL MLP's default): actor and critics
# Env steps of the run; null takes the preset's total_steps.
total_steps: null
# Uniform random actions before learning starts (PEBBLE's SAC: 5000).
random_steps: 5000
# Env steps per collector batch; each batch is followed by frames_per_batch x
# updates_per_step gradient steps, so the update-to-data ratio stays as the preset says.
# null: the SAC preset's (paper 1; cpu 1000, the block schedule).
frames_per_batch: null
eval_every: 10000
eval_episodes: 10
# Record the first evaluation episode of each evaluation as an mp4 (and to wandb).
video: false
video_size: 128
# Frames per video; null records the whole episode (software EGL: ~20-60 ms a frame).
video_frames: null
checkpoint_every: 10000
# Replay capacity; null keeps every transition of the run.
buffer_capacity: null
log_every: 1000
# torch threads; null leaves torch's default.
threads: null
# Resume from run_dir/checkpoint if it exists (true), or refuse to overwrite a run (false).
resume: true
run_dir: runs/sac/${slug:${env_id}}/seed${seed}
wandb:
  mode: offline   # offline | online | disabled
  project: sdp_torchrl

hydra:
  run:
    dir: ${run_dir}
  job:
    chdir: false
