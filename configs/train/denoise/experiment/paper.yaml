# @package _global_
# The paper's schedule: Adam, lr 1e-4, x0.1 every 60 epochs, 180 epochs.
defaults:
  - override /trainer/scheduler: step

trainer:
  epochs: 180
  optimizer: {lr: 1.0e-4}
  scheduler: {step_size: 60, gamma: 0.1}
