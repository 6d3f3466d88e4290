# "What carries SDP's gain", cell A: the reference loop's settings
# Every other cell is this study with one difference (`base: gain_cell_a`); docs/results.md
# holds the table and figure.
title: "Cell A: the reference loop's settings, SDP + PEBBLE vs PEBBLE"
note: >
  Cell A is the reference loop's settings in the library (raw reward inputs, tanh
  SAC networks, Huber TD loss, pre-training until a full-data MSE below 1e-4 within 20
  epochs, one reward Adam across phases, tanh reward output, no exploration); the rest is
  the cpu preset: 50k random steps, 100k learning steps in blocks of 1000 env steps and 1000
  updates, 48 oracle preferences, 8 every 5000 steps. The score is the true return of 5
  deterministic episodes every 10000 env steps.
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_dmcontrol
    overrides: [scale=cpu, method=pebble, env_id=dmc:cartpole-swingup, eval_every=10000, eval_episodes=5,
                fb.reward_model.input_standardization=none, sac.activation=tanh, sac.critic_loss=smooth_l1, fb.sdp.pretrain_target_mse=0.0001, fb.sdp.pretrain_max_epochs=20, fb.reward_model.one_optimizer=true]
