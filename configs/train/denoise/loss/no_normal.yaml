# Ablation: full loss without the normal term.
defaults:
  - full
  - _self_
weights: {normal: 0.0}
