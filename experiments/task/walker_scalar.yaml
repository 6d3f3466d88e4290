# @package _global_
# Walker-walk with scalar ratings (SDP + R-PEBBLE): the task of every ablation in sec:Ablation.
env_id: dmc:walker-walk
feedback: scalar
