# @package _global_
# Default CPU profile: ~15 min on 2 cores (27 train maps x 4 patches, batch 2 x 2 views).
trainer:
  epochs: 5
  batch_size: 2            # local-map patches per step (x2 augmented views)
  lr: 1.0e-3
  scheduler: step
  step_size: 4
  gamma: 0.3
  grad_clip: 1.0
  threads: 2
  log_every: 5
