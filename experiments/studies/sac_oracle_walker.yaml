# The SAC oracle (the true reward) on walker-walk at the walker feedback runs' schedule: the
# curve that says whether PEBBLE and SDP + PEBBLE can differ in that window at all.
title: SAC oracle, walker-walk, cpu preset, at the feedback runs' schedule
note: >
  50k random steps, then 102k learning steps (the walker feedback runs' 2000 exploration
  steps and 100k learning steps), the cpu preset's SAC (2x256, batch 256, blocks of 1000
  env steps and 1000 updates, ReLU networks). The score is the true return of 5
  deterministic episodes every 10000 env steps.
seeds: [0, 1, 2]
grids:
  - grid: sac_oracle_preference
    overrides: [scale=cpu, env_id=dmc:walker-walk, total_steps=152000, random_steps=50000,
                eval_every=10000, eval_episodes=5]
