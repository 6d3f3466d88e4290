# The paper's ablations on cartpole-swingup with scalar ratings (SDP + R-PEBBLE), cpu preset.
title: Ablations, cartpole-swingup, scalar ratings, cpu preset
note: >
  Every number here is from cartpole-swingup with scalar ratings, SDP + R-PEBBLE against
  R-PEBBLE, at the cpu preset. The paper ran these ablations on walker-walk (scalar) and
  cheetah-run (preferences) at 0.5-1M steps, which do not fit two CPU cores; compare
  directions, not values. The phases grid runs first: it holds the arms (sdp, baseline)
  the later grids share and copy. The high-quality grid's policy is the actor of the
  committed cpu SAC oracle (results/archive/teachers/), exported once.
seeds: [0, 1, 2]
exports:
  - run: results/archive/teachers/sac_oracle_cartpole-swingup_seed0
    to: runs/studies/_policies/cartpole_oracle_policy.pt
grids:
  - {grid: ablation_phases, overrides: [scale=cpu, task=cartpole_scalar]}
  - {grid: ablation_zero_init, overrides: [scale=cpu, task=cartpole_scalar]}
  - {grid: ablation_fake_inputs, overrides: [scale=cpu, task=cartpole_scalar]}
  - {grid: ablation_no_relabel, overrides: [scale=cpu, task=cartpole_scalar]}
  - {grid: ablation_yu2022, overrides: [scale=cpu, task=cartpole_scalar]}
  - grid: ablation_high_quality
    overrides: [scale=cpu, task=cartpole_scalar,
                high_quality_policy=runs/studies/_policies/cartpole_oracle_policy.pt]
  - {grid: ablation_data_amount, overrides: [scale=cpu, task=cartpole_scalar]}
  - {grid: ablation_budget, overrides: [scale=cpu, env_id=dmc:cartpole-swingup]}
