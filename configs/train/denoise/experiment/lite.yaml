# @package _global_
# The real-time D-Net (model=dnet_lite) distilled from the paper-size checkpoint: the full loss
# plus BCE against the teacher's soft outlier targets (its logits on every training map,
# computed once and cached: dlc.data.teacher), on the teacher's data=transfer (every training
# suite: five sensors, 5 / 10 Hz, snow and rain, low-ghost sequences; configs/train/denoise/
# data/transfer.yaml). 60 epochs with the step at 24, ~15 min on 2 cores plus ~5 min for the
# teacher's logits (30 epochs with the step at 12 stopped short: validation loss 0.823 against
# 0.728, validation F1 0.557 against 0.624).
#   python train.py denoise experiment=lite out_dir=outputs/dn/lite
defaults:
  - cpu
  - override /model: dnet_lite
  - override /data: transfer

trainer:
  epochs: 60
  scheduler: {step_size: 24, gamma: 0.3}
data:
  teacher: checkpoints/denoise_net.pt
loss:
  weights: {distill: 1.0}
