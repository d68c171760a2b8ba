# @package _global_
# The shipped paper-size D-Net (checkpoints/denoise_net.pt): trained for real recordings on
# data=transfer (every training-side suite: five sensors, 5 / 10 Hz, snow and rain, low-ghost
# sequences, wide intensity gains), the CPU profile at 30 epochs with the step at 12; ~30 min
# on 2 cores.
#   python train.py denoise experiment=transfer out_dir=outputs/dn/transfer_full3
defaults:
  - cpu
  - override /data: transfer

trainer:
  epochs: 30
  scheduler: {step_size: 12, gamma: 0.3}
