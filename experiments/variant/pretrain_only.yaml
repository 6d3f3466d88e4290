# @package _global_
# SDP without its agent update phase (fig:sensitivity_ablation_plots, leftmost): the random
# data enter the query pool, and the first session follows pre-training.
sdp: true
fb:
  sdp:
    agent_update: false
