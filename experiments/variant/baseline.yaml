# @package _global_
# PEBBLE / R-PEBBLE with the same random data as seed steps (the paper's fairness rule).
sdp: false
