# "What carries SDP's gain", cell E: reward inputs standardised by the random steps
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell E: standardised reward inputs"
note: >
  Reward inputs standardised by the random steps.
overrides: [fb.reward_model.input_standardization=random_steps]
