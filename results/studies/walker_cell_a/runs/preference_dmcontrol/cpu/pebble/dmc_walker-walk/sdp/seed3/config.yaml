env_id: dmc:walker-walk
seed: 3
method: pebble
method_args: {}
feedback: preference
sdp: true
scale: cpu
device: auto
experiment: preference
prior_policy: null
fb:
  sdp:
    pretrain: null
    agent_update: null
    pretrain_init: null
    suboptimal_source: null
    relabel_prior: null
    unsup_as_suboptimal: null
    pretrain_form: null
    pretrain_activation: null
    pretrain_max_epochs: 20
    pretrain_target_mse: 0.0001
  reward_model:
    num_members: null
    hidden_sizes: null
    feedback_activation: tanh
    lr: null
    batch_size: null
    max_epochs: null
    stop_accuracy: null
    input_standardization: none
    one_optimizer: true
  queries:
    budget: null
    per_session: null
    sampling: null
    candidate_multiplier: null
    segment_length: null
    pool_episodes: null
    teacher: null
    baseline_pool: null
  schedule:
    random_steps: null
    unsup_steps: 0
    learning_steps: null
    feedback_frequency: null
    agent_update_steps: null
    reset_updates: null
    critic_reset: null
    warmup_steps: null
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
  actor_scale: null
  critic_loss: smooth_l1
  activation: tanh
  frames_per_batch: null
eval_every: 10000
eval_episodes: 5
threads: 1
plot: true
progress: false
run_dir: runs/studies/walker_cell_a/preference_dmcontrol/cpu/pebble/dmc_walker-walk/sdp/seed3
reuse: runs/studies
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
resolved_feedback:
  sdp:
    enabled: true
    pretrain: true
    agent_update: true
    pretrain_init: pretrain
    suboptimal_source: random
    relabel_prior: true
    unsup_as_suboptimal: false
    pretrain_form: per_transition
    pretrain_activation: tanh
    pretrain_max_epochs: 20
    pretrain_target_mse: 0.0001
  reward_model:
    num_members: 3
    hidden_sizes:
    - 128
    - 128
    - 128
    - 128
    feedback_activation: tanh
    lr: 0.0003
    batch_size: 128
    max_epochs: 50
    stop_accuracy: 0.97
    input_standardization: none
    one_optimizer: true
  queries:
    kind: preference
    budget: 100
    per_session: 20
    sampling: uniform
    candidate_multiplier: 10
    segment_length: 50
    pool_episodes: 100
    teacher: oracle
    baseline_pool: paper
  schedule:
    random_steps: 50000
    unsup_steps: 0
    learning_steps: 100000
    feedback_frequency: 5000
    agent_update_steps: null
    reset_updates: 100
    critic_reset: true
    warmup_steps: 0
  scale: cpu
  note: 'cpu scale: 100000 learning steps after the 50000 random steps (the sub-optimal
    data, as the paper) and the exploration (paper: 1M or 500k steps in all); feedback
    every 5000 env steps, 5% of the learning window (paper 20000 of about 450k); the
    100 labels (20 a session) are spent by learning step 25000 of 100000; 0 unsupervised
    exploration steps (paper 9000); reward model 3x(128, 128, 128, 128) as the paper;
    the SAC side follows the cpu SAC preset'
resolved_device: cpu
code_version: tree-8e5c1462a70d
code_commit: 6ecbd3ccbba4ead85ef0c7a9f5dec009adf5d13f
