# Deep TAMER against SDP + R-PEBBLE on cartpole-swingup, as fig:dm_control_scalar_fb.
title: Deep TAMER vs SDP + R-PEBBLE, cartpole-swingup, cpu preset
note: >
  Deep TAMER's teacher is the committed cpu SAC oracle of cartpole
  (results/archive/teachers/README.md); its labels are per state-action, so its budget is the
  100 segments' 50 x 100 = 5000 (the paper's rule). The report compares it against
  SDP + R-PEBBLE at 100 ratings.
seeds: [0, 1, 2, 3, 4]
grids:
  - grid: scalar_dmcontrol
    overrides: [scale=cpu, env_id=dmc:cartpole-swingup, sdp=true, eval_every=10000,
                eval_episodes=5]
  - grid: scalar_dmcontrol_deep_tamer
    overrides: [scale=cpu, env_id=dmc:cartpole-swingup, fb.queries.budget=5000,
                method_args.teacher_checkpoint=results/archive/teachers/sac_oracle_cartpole-swingup_seed0,
                eval_every=10000, eval_episodes=5]
    join: [scalar_dmcontrol]
