"""Training: one generic :class:`Trainer` for every network, driven by a :class:`Task`."""

from dlc.train.trainer import (
    Task,
    TaskSetup,
    Trainer,
    TrainerConfig,
    export_weights,
    load_checkpoint,
    load_model_weights,
)

__all__ = [
    "Task",
    "TaskSetup",
    "Trainer",
    "TrainerConfig",
    "export_weights",
    "load_checkpoint",
    "load_model_weights",
]
