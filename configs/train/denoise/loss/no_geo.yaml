# Ablation: full loss without the geo term.
defaults:
  - full
  - _self_
weights: {geo: 0.0}
