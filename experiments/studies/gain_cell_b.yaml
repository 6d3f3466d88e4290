# "What carries SDP's gain", cell B: the baseline's random steps stay out of its query pool (still in its agent buffer)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell B: PEBBLE with its random steps out of its query pool"
note: >
  The baseline's random steps stay out of its query pool (still in its agent buffer).
overrides: [sdp=false, fb.queries.baseline_pool=online]
