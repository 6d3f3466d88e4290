# fig:transfer_exp's walker pair: SDP with prior-task data (walker-stand), SDP with
# target-task random data, and PEBBLE given the prior data, on walker-walk.
title: Transfer, walker-stand to walker-walk, cpu preset
note: >
  The paper gives the transfer results only as a figure, so the report has no paper
  column. SDP on target-task data against SDP on prior-task data is called comparable by
  the paper: read the two-sided p.
seeds: [0, 1, 2]
grids:
  - grid: transfer_exp
    overrides: [scale=cpu, pair=walker]
