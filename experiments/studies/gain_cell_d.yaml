# "What carries SDP's gain", cell D: ReLU SAC networks (the paper's)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell D: ReLU SAC networks"
note: >
  ReLU SAC networks (the paper's).
overrides: [sac.activation=relu]
