# python train.py denoise [overrides]  -- D-Net training (dlc.train.denoise_task).
# Shared groups (trainer, geometry, ...) come from the configs/ root on the search path.
defaults:
  - model: dnet
  - loss: full
  - data: synthetic        # synthetic | paris
  - trainer: default
  - geometry/neighbors@geometry.neighbors: octree
  - _self_
  - experiment: cpu        # cpu | paper | ablation | smoke: override the groups above

# The task builder: make_denoise_task(model, loss, data, seed) -> dlc.train.TaskSetup, with
# the model, loss and data nodes instantiated from their _target_.
task:
  _target_: dlc.train.denoise_task.make_denoise_task
  model: ${model}
  loss: ${loss}
  data: ${data}
  seed: ${trainer.seed}
# resume: true = continue out_dir/last.ckpt (an error when there is none) | auto = continue it
# when it exists, else start | false = start; out_dir must then hold no earlier training
# (last/best.ckpt, metrics.jsonl, summary.json, tb/) unless overwrite=true, which removes it.
resume: false
overwrite: false
out_dir: outputs/train/denoise/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  sweep:
    dir: ${out_dir}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:   # sweep subdirs name the swept choices, not paths
        exclude_keys: [out_dir, resume, overwrite, data.root, data.cache_dir, trainer.epochs, experiment]
