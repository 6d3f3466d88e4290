# RUNE: recipes/pebble.py with method=rune. method_args: beta_init, beta_decay.
defaults:
  - pebble
  - _self_
method: rune
