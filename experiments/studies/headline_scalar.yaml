# R-PEBBLE against SDP + R-PEBBLE on cartpole-swingup, 100 ratings (the preset's chosen
# budget), cpu preset, 5 seeds. Issue "The paper's effect, shown", point 5.
title: R-PEBBLE vs SDP + R-PEBBLE, cartpole-swingup, 100 ratings, cpu preset
note: >
  Not a row of the paper: tab:scalar_feedback_dmc_final_performance has walker-walk,
  cheetah-run and quadruped-walk only. Cartpole is the task the cpu preset learns on in
  the time a 2-core machine has. The paper gives no scalar budget per task; 100 is the
  preset's choice (its note says so).
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: scalar_dmcontrol
    overrides: [scale=cpu, env_id=dmc:cartpole-swingup, eval_every=10000, eval_episodes=5]
