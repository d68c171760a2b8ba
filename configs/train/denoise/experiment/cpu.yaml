# @package _global_
# Default CPU profile: ~15 min on 2 cores (about 250 keyframe local maps of the synthetic
# training sequences, one patch per map and epoch, batch 2 x 2 views, ~40 s per epoch; the
# local-map cache takes ~3 min more the first time).
defaults:
  - override /trainer/scheduler: step

trainer:
  epochs: 20
  batch_size: 2            # local-map patches per step (x2 augmented views)
  optimizer: {lr: 1.0e-3}
  scheduler: {step_size: 8, gamma: 0.3}
  grad_clip: 1.0
  threads: 2
  log_every: 5
