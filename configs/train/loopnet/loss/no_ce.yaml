# Ablation: without the overlap classification loss.
_target_: dlc.losses.loop.loop_loss
_partial_: true
w_ce: 0.0
w_reg: 1.0
sigma_bins: 1.0
