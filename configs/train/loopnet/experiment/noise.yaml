# @package _global_
# LC-Net for noisy scenes (checkpoints/README.md, lc_net.pt): the five-sensor LC-Net fine-tuned
# on data=noise (the shipped data pooled with falling snow / rain sequences) where half of the
# keyframes, query and candidate drawn independently, are first cleaned by the real-time D-Net
# (denoiser=dnet, the pipeline's default): it learns raw noisy keyframes and the D-Net keyframes
# the full pipeline hands it alike. 20 epochs of 2048 pairs, Adam 3e-4 x0.96 per epoch.
#   python scripts/make_synthetic.py suite=sensors / suite=weather / suite=noise_val
#   python train.py loopnet experiment=noise out_dir=outputs/train/loopnet_noise
defaults:
  - /denoiser@data.denoiser: dnet
  - override /data: noise

init_from: checkpoints/lc_net.pt
trainer:
  epochs: 20
  optimizer: {lr: 3.0e-4}
  scheduler: {gamma: 0.96}
