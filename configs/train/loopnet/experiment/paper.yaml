# @package _global_
# The paper's schedule: Adam, lr 5e-4, x0.98 per epoch, 280 epochs.
trainer:
  epochs: 280
  lr: 5.0e-4
  scheduler: exponential
  gamma: 0.98
data:
  epoch_size: 8192
