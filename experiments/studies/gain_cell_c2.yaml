# "What carries SDP's gain", cell C2: SDP without the agent update phase (the paper's phase ablation)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell C2: SDP without the agent update phase"
note: >
  SDP without the agent update phase (the paper's phase ablation).
seeds: [0, 1, 2]
overrides: [sdp=true, fb.sdp.agent_update=false]
