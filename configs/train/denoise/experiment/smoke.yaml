# @package _global_
# A few steps, for tests and CI.
trainer:
  epochs: 2
  batch_size: 1
  max_steps_per_epoch: 2
  max_val_steps: 1
  progress: false
data:
  patches_per_map: 1
  val_patches_per_map: 1
  patch: {n_query: 64, n_context: 192, n_gt: 96}
