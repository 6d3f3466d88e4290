# @package _global_
# PEBBLE / R-PEBBLE with the same sub-optimal data as seed steps (the paper's fairness rule):
# the random data, or in transfer_exp the prior task's.
sdp: false
