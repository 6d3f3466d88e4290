# "What carries SDP's gain", cell C1: SDP without reward pre-training (agent update phase kept)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell C1: SDP without reward pre-training"
note: >
  SDP without reward pre-training (agent update phase kept).
seeds: [0, 1, 2]
overrides: [sdp=true, fb.sdp.pretrain=false]
