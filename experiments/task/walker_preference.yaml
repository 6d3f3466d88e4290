# @package _global_
# Walker-walk with preferences (SDP + PEBBLE): the Yu et al. (2022) comparison of
# sec:sdp_component_studies ("following standard preference learning (PEBBLE)").
env_id: dmc:walker-walk
feedback: preference
