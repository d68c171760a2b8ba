# lr x gamma every step_size epochs (the trainer steps the scheduler once per epoch).
_target_: torch.optim.lr_scheduler.StepLR
_partial_: true
step_size: 60
gamma: 0.1
