# Deep TAMER (scalar feedback baseline): recipes/pebble.py with method=deep_tamer.
# The paper ran it without SDP; sdp=true is an extra.
defaults:
  - pebble
  - _self_
method: deep_tamer
feedback: scalar
sdp: false
method_args:
  # The oracle recipe's run folder for this task and seed 0 (python recipes/sac.py env_id=...).
  teacher_checkpoint: runs/sac/${slug:${env_id}}/seed0
