# @package _global_
# Cheetah-run with preferences (SDP + PEBBLE): the appendix's phase, fake-input, data-amount
# and high-quality-data studies.
env_id: dmc:cheetah-run
feedback: preference
