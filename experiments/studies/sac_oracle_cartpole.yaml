# The SAC oracle (the true reward) on cartpole-swingup at the feedback runs' schedule: the
# curve that says whether an effect can show in the learning window at all.
title: SAC oracle, cartpole-swingup, cpu preset, at the feedback runs' schedule
note: >
  50k random steps then 200k learning steps, as the cartpole feedback runs of the cpu
  preset. The SAC oracle is the paper's upper bound; a feedback arm can only leave the
  swing-up plateau in a window where the oracle does.
seeds: [0, 1, 2]
grids:
  - grid: sac_oracle_preference
    overrides: [scale=cpu, env_id=dmc:cartpole-swingup, total_steps=250000, random_steps=50000,
                eval_every=10000, eval_episodes=5]
