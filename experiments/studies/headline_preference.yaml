# The headline: PEBBLE against SDP + PEBBLE on cartpole-swingup, 48 preferences (the
# preset's budget), cpu preset, 5 seeds. Issue "The paper's effect, shown", point 5.
title: PEBBLE vs SDP + PEBBLE, cartpole-swingup, 48 preferences, cpu preset
note: >
  tab:preference_learning_dmcontrol_final_performance's cartpole row at the cpu preset
  (its note in each run's config.yaml says how it is scaled down: 50k random steps, then
  100k learning steps, feedback every 5000, reward inputs standardised by the random steps
  since session 20; 200k and 10000 with raw inputs before). The score is the true return
  of 5 deterministic episodes every 10000 env steps.
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_dmcontrol
    overrides: [scale=cpu, method=pebble, env_id=dmc:cartpole-swingup, eval_every=10000,
                eval_episodes=5]
