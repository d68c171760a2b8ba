# @package _global_
# Default CPU profile: ~15 min on 2 cores.
trainer:
  epochs: 12
  batch_size: 2            # local-map patches per step (x2 augmented views)
  lr: 1.0e-3
  scheduler: step
  step_size: 8
  gamma: 0.3
  grad_clip: 1.0
  threads: 2
