# R-PEBBLE against SDP + R-PEBBLE on cartpole-swingup, 100 ratings (the preset's chosen
# budget), cpu preset, 5 seeds. Issue "The paper's effect, shown", point 5.
title: R-PEBBLE vs SDP + R-PEBBLE, cartpole-swingup, 100 ratings, cpu preset
note: >
  tab:scalar_feedback_dmc_final_performance's cartpole row at the cpu preset. The paper
  gives no scalar budget per task; 100 is the preset's choice (its note says so).
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: scalar_dmcontrol
    overrides: [scale=cpu, env_id=dmc:cartpole-swingup, eval_every=10000, eval_episodes=5]
