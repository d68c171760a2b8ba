# @package _global_
# Loss ablation profile: the same data as `cpu`, a shorter schedule (~5 min per run on 2
# cores), so that the sweep  python train.py denoise -m experiment=ablation
# loss=full,no_geo,no_rep,no_normal,no_outlier  compares like with like (its `full` row
# included) in about 25 minutes.
defaults:
  - override /trainer/scheduler: step

trainer:
  epochs: 6
  batch_size: 2
  optimizer: {lr: 1.0e-3}
  scheduler: {step_size: 4, gamma: 0.3}
  grad_clip: 1.0
  threads: 2
  log_every: 5
