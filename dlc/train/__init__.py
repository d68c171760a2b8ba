"""Training: one generic :class:`Trainer` for every network, driven by a :class:`Task`.

Modules: ``task`` (the Task contract), ``config`` (TrainerConfig), ``trainer`` (the loop),
``rng`` (seeding, RNG state), ``run`` (``train(cfg)``, behind ``train.py``), one task per
network (``denoise_task`` + ``denoise_data``, ``loopnet_task``) and ``export`` (inference
checkpoints, D-Net threshold calibration). Checkpoint I/O lives in :mod:`dlc.checkpoint`.
"""

from dlc.train.config import TrainerConfig
from dlc.train.task import Task, TaskSetup
from dlc.train.trainer import Trainer

__all__ = ["Task", "TaskSetup", "Trainer", "TrainerConfig"]
