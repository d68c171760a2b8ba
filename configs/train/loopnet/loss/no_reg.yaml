# Ablation: without the yaw regression loss.
w_ce: 1.0
w_reg: 0.0
sigma_bins: 1.0
