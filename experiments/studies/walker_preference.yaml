# PEBBLE against SDP + PEBBLE on walker-walk, 100 preferences (the preset's budget).
title: PEBBLE vs SDP + PEBBLE, walker-walk, 100 preferences, cpu preset
note: >
  tab:preference_learning_dmcontrol_final_performance's walker-walk row at the cpu preset
  (100k learning steps after 50k random steps and 2000 exploration steps).
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_dmcontrol
    overrides: [scale=cpu, method=pebble, env_id=dmc:walker-walk, eval_every=10000,
                eval_episodes=5]
