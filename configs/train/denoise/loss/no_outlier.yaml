# Ablation: full loss without the outlier term.
defaults:
  - full
  - _self_
weights: {outlier: 0.0}
