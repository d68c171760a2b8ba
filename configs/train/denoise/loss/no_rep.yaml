# Ablation: full loss without the rep term.
defaults:
  - full
  - _self_
weights: {rep: 0.0}
