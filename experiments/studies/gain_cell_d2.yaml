# "What carries SDP's gain", cell D2: the l2 TD loss (the paper's)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell D2: the l2 TD loss"
note: >
  The l2 TD loss (the paper's).
seeds: [0, 1, 2]
overrides: [sac.critic_loss=l2]
