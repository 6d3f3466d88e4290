# @package _global_
# The prior rows stay at r_min in every relabel (sec:effect_relabel_replay_buffer).
sdp: true
fb:
  sdp:
    relabel_prior: false
