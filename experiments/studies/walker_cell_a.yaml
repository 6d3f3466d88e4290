# PEBBLE against SDP + PEBBLE on walker-walk, 100 preferences, under gain cell A's settings
# (experiments/studies/gain_cell_a.yaml); walker_preference.yaml is the same comparison with
# the cpu preset's own settings (ReLU SAC networks, l2 TD loss, standardised reward inputs).
title: "PEBBLE vs SDP + PEBBLE, walker-walk, 100 preferences, gain cell A's settings"
note: >
  Cell A's settings on walker-walk: raw reward inputs, tanh SAC networks, Huber TD loss,
  pre-training until a full-data MSE below 1e-4 within 20 epochs, one reward Adam across
  phases, tanh reward output, no exploration (the walker preset's 2000 exploration steps
  are dropped, as cartpole's preset drops them); the rest is the cpu preset: 50k random
  steps, 100k learning steps in blocks of 1000 env steps and 1000 updates, 100 oracle
  preferences, 20 every 5000 steps. The score is the true return of 5 deterministic episodes every 10000 env
  steps. The SAC oracle learns in this window (study sac_oracle_walker).
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_dmcontrol
    overrides: [scale=cpu, method=pebble, env_id=dmc:walker-walk, eval_every=10000, eval_episodes=5,
                fb.reward_model.input_standardization=none, sac.activation=tanh, sac.critic_loss=smooth_l1, fb.sdp.pretrain_target_mse=0.0001, fb.sdp.pretrain_max_epochs=20, fb.reward_model.one_optimizer=true,
                fb.reward_model.feedback_activation=tanh, fb.schedule.unsup_steps=0]
