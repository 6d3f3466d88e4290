# "What carries SDP's gain", cell F: PEBBLE keeps its critic after the first session (no reset)
# Every cell is cell A with one difference; docs/results.md holds the table and figure.
base: gain_cell_a
title: "Cell F: PEBBLE without its critic reset"
note: >
  PEBBLE keeps its critic after its first session (the reference loop's reset line puts the
  critic's own parameters back, so it never resets it; an SDP run has no reset after its
  first session either).
overrides: [sdp=false, fb.schedule.critic_reset=false]
