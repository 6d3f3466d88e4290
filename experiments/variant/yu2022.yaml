# @package _global_
# Yu et al. (2022) (sec:sdp_component_studies): the random data sit in the agent buffer at
# r_min and are never relabelled; no pre-training, no agent update phase; PEBBLE as usual.
sdp: true
fb:
  sdp:
    pretrain: false
    agent_update: false
    relabel_prior: false
