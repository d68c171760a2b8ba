# @package _global_
# The paper's schedule: Adam, lr 5e-4, x0.98 per epoch (trainer/scheduler: exponential),
# 280 epochs.
trainer:
  epochs: 280
  optimizer: {lr: 5.0e-4}
  scheduler: {gamma: 0.98}
data:
  epoch_size: 8192
