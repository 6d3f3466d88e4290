# @package _global_
# Zero-weight initialisation in place of pre-training (sec:zero_weight_study).
sdp: true
fb:
  sdp:
    pretrain_init: zero
