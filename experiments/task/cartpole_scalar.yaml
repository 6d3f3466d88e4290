# @package _global_
# Cartpole-swingup with scalar ratings: not a paper ablation task; a short cpu check
# (its episodes and cpu budget are the smallest of the DMControl rows).
env_id: dmc:cartpole-swingup
feedback: scalar
