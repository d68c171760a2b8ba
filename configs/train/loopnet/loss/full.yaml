# L = w_ce * L_ce (overlap cross-entropy) + w_reg * L_reg (circular yaw cross-entropy).
_target_: dlc.losses.loop.loop_loss
_partial_: true
w_ce: 1.0
w_reg: 1.0
sigma_bins: 1.0           # width of the wrapped-Gaussian yaw target, in yaw bins
