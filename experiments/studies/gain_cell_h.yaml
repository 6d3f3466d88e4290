# "What carries SDP's gain", cell H: cell G's PEBBLE (SDP's agent update phase on its
# untrained reward model, no critic reset) with its random steps out of its query pool: one
# difference from cell G, and one from cell C1 (SDP without pre-training), whose random steps
# keep their r_min label through the phase. docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell H: PEBBLE with SDP's agent update phase and SDP's query pool"
note: >
  Cell G's PEBBLE with its random steps in its agent buffer but out of its query pool, as
  SDP's are: its first queries come from the warm-up's transitions. What still separates it
  from SDP without pre-training (cell C1) is the reward the random steps carry during the
  phase: the untrained model's here, r_min there.
overrides: [sdp=false, fb.schedule.critic_reset=false, fb.schedule.warmup_steps=5000,
            fb.queries.baseline_pool=online]
