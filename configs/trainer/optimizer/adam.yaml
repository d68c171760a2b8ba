# Adam over the task's trainable parameters (dlc.train.Trainer calls it with them).
_target_: torch.optim.Adam
_partial_: true
lr: 1.0e-3
betas: [0.9, 0.999]
weight_decay: 0.0
