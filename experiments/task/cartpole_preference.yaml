# @package _global_
# Cartpole-swingup with preferences: not a paper ablation task; a short cpu check.
env_id: dmc:cartpole-swingup
feedback: preference
