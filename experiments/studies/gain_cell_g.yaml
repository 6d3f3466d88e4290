# "What carries SDP's gain", cell G: cell F's PEBBLE (cell A's, without its critic reset)
# takes SDP's agent update phase before its first session, on its untrained reward model:
# one difference from cell F. docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell G: PEBBLE with SDP's agent update phase, on its untrained reward model"
note: >
  Cell F's PEBBLE (no critic reset after its first session, as SDP + PEBBLE has none) with
  SDP's agent update phase before that session: a critic reset with its 100 updates, then
  5000 env steps of SAC (5000 updates) on its untrained reward model, their transitions in
  its query pool. That is SDP's phase without reward pre-training, the r_min labels or
  SDP's pool rule; its sessions then fall on SDP + PEBBLE's steps.
overrides: [sdp=false, fb.schedule.critic_reset=false, fb.schedule.warmup_steps=5000]
