# MRN: recipes/pebble.py with method=mrn. method_args: meta_steps (per task by default), inner_lr.
defaults:
  - pebble
  - _self_
method: mrn
