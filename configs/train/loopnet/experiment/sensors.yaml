# @package _global_
# The shipped LC-Net (checkpoints/README.md): data=sensors (the HDL-64 loop sequences pooled
# with the five-sensor suite, `python scripts/make_synthetic.py suite=sensors`), 60 epochs of
# 2048 pairs, Adam 1e-3 x0.96 per epoch; ~20 min on 2 cores once the keyframe banks are cached.
#   python train.py loopnet experiment=sensors out_dir=outputs/train/loopnet_sensors60
defaults:
  - override /data: sensors

trainer:
  epochs: 60
  scheduler: {gamma: 0.96}
