# PEBBLE against SDP + PEBBLE on the paper's five Meta-World tasks, cpu preset.
title: PEBBLE vs SDP + PEBBLE, Meta-World, cpu preset
note: >
  tab:preference_learning_metaworld_final_performance at the cpu preset: the paper's
  budgets, queries per session and disagreement sampling, feedback 5x as often (each run's
  note says so). Scores are success rates in %.
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_metaworld
    overrides: [scale=cpu, method=pebble]
