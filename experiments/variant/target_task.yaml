# @package _global_
# SDP + PEBBLE on the target task's own random-policy data (transfer_exp only:
# recipes/transfer.py data=target; fig:transfer_exp's purple curve).
sdp: true
data: target
