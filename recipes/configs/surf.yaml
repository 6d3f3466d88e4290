# SURF: recipes/pebble.py with method=surf (segments of 60, 200 reward epochs).
# method_args: confidence, unlabeled_ratio, loss_weight, crop_min, crop_max.
defaults:
  - pebble
  - _self_
method: surf
