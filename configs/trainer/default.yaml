# dlc.train.TrainerConfig: one generic trainer for every network.
epochs: 10
batch_size: 4
val_batch_size: null
num_workers: 0
lr: 1.0e-3
weight_decay: 0.0
betas: [0.9, 0.999]
scheduler: step          # step | exponential | none (stepped once per epoch)
step_size: 60            # epochs between lr x gamma (step)
gamma: 0.1               # lr factor per step_size epochs (step) or per epoch (exponential)
grad_clip: 1.0           # max global gradient norm, 0 = off
precision: fp32          # fp32 | bf16 (autocast)
seed: 0
max_steps_per_epoch: null
max_val_steps: null
log_every: 10
monitor: null            # default: the task's monitored validation metric
monitor_mode: null
progress: true
resume: false           # train.py maps the top-level resume=true here
threads: null
device: auto             # auto | cpu | cuda
tensorboard: true
