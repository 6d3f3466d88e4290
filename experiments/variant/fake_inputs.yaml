# @package _global_
# Pre-training on N(0, 1) observations and actions; the agent buffer keeps the true random
# data (sec:fake_input_study).
sdp: true
fb:
  sdp:
    suboptimal_source: fake
