# "What carries SDP's gain", cell G: PEBBLE learns for one feedback period before its first
# session, as SDP's agent update phase does, without SDP's pre-training or r_min labels.
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell G: PEBBLE with SDP's agent update phase, on its untrained reward model"
note: >
  PEBBLE takes 5000 env steps of SAC (5000 updates) on its untrained reward model before its
  first session, their transitions in its query pool, and keeps its critic after that
  session: the shape of SDP's agent update phase (whose critic is not reset after the first
  session either) without reward pre-training, the r_min labels or SDP's pool rule. Its
  sessions then fall on SDP + PEBBLE's steps.
overrides: [sdp=false, fb.schedule.warmup_steps=5000, fb.schedule.critic_reset=false]
