# @package _global_
# The five-sensor LC-Net fine-tuned on its own data (data=sensors, clear scenes) with range images
# that show each pixel's supported return (model.pixel_return=supported: the nearest return on a
# surface) instead of the nearest: a single snowflake or stray echo no longer hides the
# structure behind it. The shipped lc_net.pt uses that rule with its closest-trained weights;
# this fine-tune did worse than them (checkpoints/README.md). 20 epochs of 2048 pairs from the
# shipped weights, Adam 3e-4 x0.96 per epoch.
#   python scripts/make_synthetic.py suite=sensors
#   python train.py loopnet experiment=supported_pixels out_dir=outputs/train/loopnet_supported
defaults:
  - override /data: sensors

init_from: checkpoints/lc_net.pt
model:
  pixel_return: supported
trainer:
  epochs: 20
  optimizer: {lr: 3.0e-4}
  scheduler: {gamma: 0.96}
