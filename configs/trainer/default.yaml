# dlc.train.TrainerConfig: one generic trainer for every network.
defaults:
  - optimizer: adam      # configs/trainer/optimizer: a _partial_ torch.optim factory
  - scheduler: step      # configs/trainer/scheduler: step | exponential | constant (per epoch)
  - _self_

epochs: 10
batch_size: 4
val_batch_size: null
num_workers: 0
grad_clip: 1.0           # max global gradient norm, 0 = off
precision: fp32          # fp32 | bf16 (autocast)
seed: 0
max_steps_per_epoch: null
max_val_steps: null
log_every: 10
monitor: null            # default: the task's monitored validation metric
monitor_mode: null
progress: true
resume: ${resume}        # the training config's top-level resume=true|false|auto
overwrite: ${overwrite}  # the training config's top-level overwrite=true|false
threads: null
device: auto             # auto | cpu | cuda
tensorboard: true
