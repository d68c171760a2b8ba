# @package _global_
# The real-time D-Net (model=dnet_lite) distilled from the paper-size checkpoint: the full loss
# plus BCE against the teacher's soft outlier targets (its logits on every training map,
# computed once and cached: dlc.data.teacher), on the teacher's data=transfer (every training
# suite: five sensors, 5 / 10 Hz, snow and rain, low-ghost sequences; configs/train/denoise/
# data/transfer.yaml). 120 epochs with the step at 48, ~28 min on 2 cores plus ~5 min for the
# teacher's logits. Shorter schedules stopped short: best validation loss / F1 0.823 / 0.557 at
# 30 epochs (step 12), 0.728 / 0.624 at 60 (step 24), 0.695 / 0.642 at 90 (step 36), 0.683 /
# 0.656 at 120.
#   python train.py denoise experiment=lite out_dir=outputs/dn/lite
defaults:
  - cpu
  - override /model: dnet_lite
  - override /data: transfer

trainer:
  epochs: 120
  scheduler: {step_size: 48, gamma: 0.3}
data:
  teacher: checkpoints/denoise_net.pt
loss:
  weights: {distill: 1.0}
