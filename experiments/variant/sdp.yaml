# @package _global_
# The full SDP: both phases on random-policy data, prior data relabelled (FeedbackConfig defaults).
sdp: true
