# python train.py loopnet [overrides]: LC-Net on pairs mined from the synthetic training
# sequences (10-18; 19 validates; the test sequences 00/02/05/08/60/70 are never used).
# Default profile: ~20 min on 2 CPU cores. `experiment=paper`: Adam 5e-4, x0.98/epoch, 280 epochs.
defaults:
  - model: range          # range | point (FG-Conv-style point convolution)
  - loss: full            # full | no_ce | no_reg
  - data: synthetic
  - trainer: default      # shared configs/trainer
  - sensor: hdl64         # shared configs/sensor: the range-image projection
  - _self_
  - experiment: null      # paper: overrides the profile below
  - override trainer/scheduler: exponential

# The task builder: make_loopnet_task(model, loss, data, sensor, seed) -> dlc.train.TaskSetup,
# with the model, loss and data nodes instantiated from their _target_.
task:
  _target_: dlc.train.loopnet_task.make_loopnet_task
  model: ${model}
  loss: ${loss}
  data: ${data}
  sensor: ${sensor}
  seed: ${trainer.seed}
out_dir: outputs/train/loopnet/${now:%Y-%m-%d_%H-%M-%S}
# resume: true = continue out_dir/last.ckpt (an error when there is none) | auto = continue it
# when it exists, else start | false = start; out_dir must then hold no earlier training
# (last/best.ckpt, metrics.jsonl, summary.json, tb/) unless overwrite=true, which removes it.
resume: false
overwrite: false
init_from: null            # a checkpoint whose weights start the network (fine-tuning)

trainer:
  epochs: 12               # x data.epoch_size 2048 pairs: ~770 steps, ~20 min on the shared 2 cores
  batch_size: 32
  val_batch_size: 128
  optimizer: {lr: 1.0e-3}
  scheduler: {gamma: 0.85} # per epoch
  grad_clip: 5.0
  threads: 1               # one thread is ~3x faster than two on a loaded 2-core machine
  log_every: 10

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
