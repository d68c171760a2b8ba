# The real-time D-Net (denoises every keyframe at 10 Hz on two CPU cores): the paper's architecture (two scales, per-scale MLP
# max-pooled, LSTM over the scales, head) at 7 % of its cost: 8 + 8 neighbours instead of
# 16 + 16, MLP 16 -> 32 -> 64 instead of 16 -> 64 -> 256, LSTM hidden 32, head 32; 0.14 MFLOP
# per point against 1.96. Beyond the teacher it reads each point's line-of-sight gap
# (dlc.geometry.visibility: returns behind glass), which it cannot learn from the teacher but
# from the labels. Trained by distilling dnet (experiment=lite).
defaults:
  - dnet
  - _self_
k_small: 8
k_large: 8
widths: [16, 32, 64]
lstm_hidden: 32
head: [32]
visibility_feature: true
