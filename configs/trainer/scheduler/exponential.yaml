# lr x gamma every epoch.
_target_: torch.optim.lr_scheduler.ExponentialLR
_partial_: true
gamma: 0.1             # per epoch
