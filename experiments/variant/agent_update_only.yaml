# @package _global_
# SDP without reward pre-training (fig:sensitivity_ablation_plots, leftmost): the randomly
# initialised model, prior rows at r_min, then the agent update phase.
sdp: true
fb:
  sdp:
    pretrain: false
