# Ablation: without the overlap classification loss.
w_ce: 0.0
w_reg: 1.0
sigma_bins: 1.0
