# python train.py denoise [overrides]  -- D-Net training (dlc.train.denoise_task).
# Shared groups (trainer, geometry, ...) come from the configs/ root on the search path.
defaults:
  - model: dnet
  - loss: full
  - data: synthetic
  - trainer: default
  - geometry/neighbors@geometry.neighbors: octree
  - experiment: cpu
  - _self_

task: denoise
resume: false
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
        exclude_keys: [out_dir, resume, data.root, data.cache_dir, trainer.epochs, experiment]
