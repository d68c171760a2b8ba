# @package _global_
# The shipped narrow-field-of-view LC-Net (checkpoints/README.md, lc_net_narrow.pt): the
# five-sensor LC-Net (checkpoints/lc_net.pt) fine-tuned on the Livox Avia sequences with 40 m of
# trailing context (data=narrow_fov), 30 epochs of 2048 pairs, Adam 3e-4 x0.96 per epoch.
#   python train.py loopnet experiment=narrow_fov out_dir=outputs/train/loopnet_narrow
defaults:
  - override /data: narrow_fov

init_from: checkpoints/lc_net.pt
trainer:
  epochs: 30
  optimizer: {lr: 3.0e-4}
  scheduler: {gamma: 0.96}
