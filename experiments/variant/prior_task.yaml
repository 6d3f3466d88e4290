# @package _global_
# SDP + PEBBLE on a prior task's sub-optimal data (transfer_exp only: recipes/transfer.py's
# data switch; fig:transfer_exp's green curve).
sdp: true
data: prior
