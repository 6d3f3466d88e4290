# RUNE, SURF and MRN, each with and without SDP, on cartpole-swingup, 48 preferences.
title: RUNE, SURF and MRN vs SDP + each, cartpole-swingup, 48 preferences, cpu preset
note: >
  The other three rows of tab:preference_learning_dmcontrol_final_performance's cartpole
  block, at the cpu preset; each method keeps its own options (tab:baseline_hyperparameters).
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: preference_dmcontrol
    overrides: [scale=cpu, "method=rune,surf,mrn", env_id=dmc:cartpole-swingup,
                eval_every=10000, eval_episodes=5]
