# @package _global_
# The real-time D-Net (model=dnet_lite) distilled from the paper-size checkpoint: the full loss
# plus BCE against the teacher's soft outlier targets (its logits on every training map,
# computed once and cached: dlc.data.teacher), on data=pipeline (the HDL-64 loop sequences
# pooled with 10 Hz motion-distorted ones: `python scripts/make_synthetic.py
# suite=pipeline_train`). 30 epochs, ~10-15 min on 2 cores.
#   python train.py denoise experiment=lite out_dir=outputs/dn/lite
defaults:
  - cpu
  - override /model: dnet_lite
  - override /data: pipeline

trainer:
  epochs: 30
  scheduler: {step_size: 12, gamma: 0.3}
data:
  teacher: checkpoints/denoise_net.pt
loss:
  weights: {distill: 1.0}
