# @package _global_
# The real-time D-Net (model=dnet_lite) distilled from the paper-size checkpoint: the default
# CPU profile and data, the full loss plus BCE against the teacher's soft outlier targets
# (its logits on every training map, computed once and cached: dlc.data.teacher).
#   python train.py denoise experiment=lite out_dir=outputs/dn/lite
defaults:
  - cpu
  - override /model: dnet_lite

data:
  teacher: checkpoints/denoise_net.pt
loss:
  weights: {distill: 1.0}
