# The real-time D-Net (issue 14): the paper's architecture (two scales, per-scale MLP
# max-pooled, LSTM over the scales, head) at 7 % of its cost: 8 + 8 neighbours instead of
# 16 + 16, MLP 16 -> 32 -> 64 instead of 16 -> 64 -> 256, LSTM hidden 32, head 32; 0.14 MFLOP
# per point against 1.96. Trained by distilling dnet (experiment=lite).
defaults:
  - dnet
  - _self_
k_small: 8
k_large: 8
widths: [16, 32, 64]
lstm_hidden: 32
head: [32]
