# The SAC oracle (the true reward) on walker-walk under gain cell A's SAC settings (tanh
# networks, Huber TD loss), at walker_cell_a's schedule: the check that this SAC can walk in
# that window at all (sac_oracle_walker ran the cpu preset's ReLU/l2 SAC).
title: SAC oracle, walker-walk, gain cell A's SAC settings, at walker_cell_a's schedule
note: >
  50k random steps, then 100k learning steps (walker_cell_a drops the walker preset's 2000
  exploration steps), the cpu preset's SAC (2x256, batch 256, blocks of 1000 env steps and
  1000 updates) with cell A's tanh hidden activation and Huber TD loss. The score is the true
  return of 5 deterministic episodes every 10000 env steps.
seeds: [0, 1, 2]
grids:
  - grid: sac_oracle_preference
    overrides: [scale=cpu, env_id=dmc:walker-walk, total_steps=150000, random_steps=50000,
                eval_every=10000, eval_episodes=5, sac.activation=tanh, sac.critic_loss=smooth_l1]
