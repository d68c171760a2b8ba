# A constant lr (factor 1 from the start).
_target_: torch.optim.lr_scheduler.ConstantLR
_partial_: true
factor: 1.0
total_iters: 0
