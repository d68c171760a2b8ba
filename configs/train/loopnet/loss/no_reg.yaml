# Ablation: without the yaw regression loss.
_target_: dlc.losses.loop.loop_loss
_partial_: true
w_ce: 1.0
w_reg: 0.0
sigma_bins: 1.0
