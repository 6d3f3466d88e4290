# PEBBLE (preferences) or R-PEBBLE (scalar ratings), with or without SDP.
# Every key is read by recipes/pebble.py (sdp_torchrl.recipes.run_pebble); tests/recipes check that.
env_id: dmc:cartpole-swingup
seed: 0
# pebble (PEBBLE / R-PEBBLE) | rune | surf | mrn (preferences) | deep_tamer (scalar).
# recipes/rune.py, surf.py, mrn.py and deep_tamer.py are this recipe with method set.
method: pebble
# The method's own options (sdp_torchrl.methods documents each), e.g.
# +method_args.beta_init=0.1 for RUNE (the + adds a key to the empty mapping); empty
# keeps the method's preset.
method_args: {}
# preference: PEBBLE (Bradley-Terry on pairs) | scalar: R-PEBBLE (MSE on ratings)
feedback: preference
# SDP + the method: reward pre-training on r_min-labelled random data, then the agent update phase.
sdp: true
# paper: the paper's tables (GPU). cpu: compressed schedule and small SAC for 2 CPU cores
# (the presets' notes, printed at start and stored in config.yaml, say how).
scale: cpu
# Where the agent, the reward model, the replay buffer and all updates run: auto (a GPU
# where torch sees one, else the CPU) | cpu | cuda | cuda:<index>. Envs, the query pool
# and the feedback store stay on the CPU. device=cuda without a GPU fails at start.
device: auto
# Which SAC table applies: preference | scalar | human.
experiment: ${feedback}
# A policy checkpoint (sdp_torchrl.data.save_policy; experiments/export_policy.py makes one
# from a recipes/sac.py run) whose fb.schedule.random_steps transitions replace the random steps as
# the sub-optimal data, collected once into run_dir/prior_data (the high-quality-data
# study); null: random steps.
prior_policy: null
# Overrides of single FeedbackConfig fields, by group (sdp_torchrl.loop.FeedbackConfig and
# its group configs document each); null keeps the preset's value. E.g.
# fb.queries.budget=100 fb.queries.sampling=disagreement fb.schedule.random_steps=5000.
fb:
  # SDP's phases (sdp_torchrl.loop.SDPConfig; sdp=true turns them on). The ablations need
  # sdp=true: phase 1 / phase 2 on or off, zero-weight initialisation instead of
  # pre-training (zero), N(0,1) pre-training inputs (fake), and relabel_prior=false = prior
  # rows kept at r_min in every relabel.
  sdp:
    pretrain: null
    agent_update: null
    pretrain_init: null        # pretrain | zero
    suboptimal_source: null    # random | fake
    relabel_prior: null
    unsup_as_suboptimal: null  # the exploration joins the sub-optimal data (SDP runs)
    pretrain_form: null        # per_transition | segment_sum
    pretrain_activation: null  # tanh | leaky_relu | sigmoid | identity
    pretrain_max_epochs: null
    pretrain_target_mse: null  # phase 1 stops below this full-data MSE (1e-3)
  # The reward model and its training per session (sdp_torchrl.loop.RewardModelConfig).
  reward_model:
    num_members: null
    hidden_sizes: null
    feedback_activation: null  # tanh | leaky_relu | sigmoid | identity
    lr: null
    batch_size: null
    max_epochs: null
    stop_accuracy: null
    input_standardization: null  # none | random_steps: inputs standardised by the random steps
    one_optimizer: null        # true: one Adam from SDP's pre-training through every session
  # What is asked, how much, and who answers (sdp_torchrl.loop.QueryConfig; the kind is
  # the feedback key above).
  queries:
    budget: null
    per_session: null
    sampling: null             # uniform | disagreement | entropy (preferences)
    candidate_multiplier: null
    segment_length: null
    pool_episodes: null
    teacher: null   # a scripted preset (oracle, mistake, ...) or human: a person in a browser
    baseline_pool: null        # paper: a baseline's random steps enter its query pool | online: not
  # Env steps of each phase (sdp_torchrl.loop.ScheduleConfig).
  schedule:
    random_steps: null
    unsup_steps: null
    # The run's length: env steps after the random steps and the exploration (the learning
    # window); the run is random + exploration + learning steps long. The cpu preset:
    # 100000 (DMControl), 148000 (Meta-World); the paper's: its SAC table's total steps
    # less the random steps and the exploration.
    learning_steps: null
    feedback_frequency: null
    agent_update_steps: null   # SDP's agent update phase; null: the feedback frequency
    reset_updates: null
    critic_reset: null         # true: the critic is reset after PEBBLE's first session | false: kept
    warmup_steps: null         # baselines: SDP's agent update phase on the untrained reward model
# The browser page of fb.queries.teacher=human (sdp_torchrl.human.HumanTeacherConfig); unused otherwise.
human:
  participant: anonymous   # a pseudonym, written into every answer line
  host: 127.0.0.1          # bind address: this machine only (0.0.0.0: the network, with a warning)
  port: 8765               # 0 picks a free port (the URL is printed)
  clip_size: 256           # clip side in pixels (a multiple of 16)
  speed: 1.0               # playback speed; 1.0 = 25 fps, a 50-step segment in 2 s
  layout: sequential       # sequential (as in the study) | side_by_side
  practice_pairs: 2        # random-behaviour pairs practised before the first session
  instructions_file: null  # a text file replacing the paper's instructions, one per line
  advice_file: null        # a text file replacing the paper's advice, one per line
  open_browser: false      # open the page in this machine's browser
  token: null              # the URL's secret; null: drawn once, kept in <run_dir>/human/token (a study has one)
  timeout_s: null          # give up on a session after this many seconds; null waits
# Overrides of single SACConfig fields; null keeps the preset's value.
sac:
  hidden_sizes: null
  batch_size: null
  actor_lr: null
  critic_lr: null
  alpha_lr: null
  init_temperature: null
  tau: null
  target_update_freq: null
  actor_scale: null        # bounded_tanh (paper) | biased_softplus (cpu preset)
  critic_loss: null        # l2 (paper) | smooth_l1 (TorchRL SACLoss's default)
  activation: null         # relu (paper) | tanh (TorchRL MLP's default): actor and critics
  frames_per_batch: null   # env steps collected before their updates (paper 1, cpu 1000)
eval_every: 10000
eval_episodes: 10
# torch threads; null leaves torch's default.
threads: null
# Write a learning-curve plot (curve.png) at the end.
plot: true
progress: true
run_dir: runs/${method}/${feedback}/${slug:${env_id}}/${sdp_name:${sdp}}/seed${seed}
# A folder searched, before training, for a finished run with the same settings (every
# resolved value but the folder, names and logging; sdp_torchrl.training.config_key):
# its results are copied instead of training again. The experiment grids set it so that
# the arms they share run once. null: always train.
reuse: null
wandb:
  mode: offline   # offline | online | disabled
  project: sdp_torchrl

hydra:
  run:
    dir: ${run_dir}
  job:
    chdir: false
