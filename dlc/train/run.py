"""The training entry point behind ``train.py``: compose -> build the task -> fit."""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dlc.train.config import TrainerConfig
from dlc.train.distributed import dist_env
from dlc.train.run_dir import prepare_out_dir
from dlc.train.trainer import Trainer


def init_weights(task, path: str | Path) -> None:
    """Start ``task``'s network from the weights of checkpoint ``path`` (fine-tuning; a
    training or exported checkpoint of the same network, refused clearly otherwise). A resumed
    run then continues from its own ``last.ckpt``."""
    from hydra.utils import to_absolute_path

    from dlc.checkpoint import check_model_name, load_checkpoint, load_network_weights

    path = to_absolute_path(str(path))
    ckpt = load_checkpoint(path)
    check_model_name(ckpt, task.model_name, path)
    load_network_weights(task.model, ckpt, path)
    print(f"initialised {task.model_name} from {path}", flush=True)


def train(cfg: DictConfig, out_dir: str | Path | None = None) -> dict:
    """Train the task of a composed ``configs/train/<task>/train.yaml``.

    ``cfg.task`` names the task builder (``_target_``) and its arguments (the instantiated
    ``model``, ``loss``, ``data`` nodes, ...); ``cfg.trainer`` holds the trainer settings with
    ``_partial_`` optimizer and scheduler nodes. The run goes to ``out_dir`` (default: the Hydra
    run directory), which is checked against ``resume`` / ``overwrite`` before the task and its
    data are built (:func:`dlc.train.run_dir.prepare_out_dir`). ``cfg.init_from`` (optional)
    starts the network from a checkpoint's weights (``auto``: the one the task's data
    suggests, :attr:`dlc.train.task.TaskSetup.init_from`). Returns the trainer's summary,
    with ``init_from``: the checkpoint it started from (None: from scratch).
    """
    from hydra.utils import instantiate

    if out_dir is None:
        from hydra.core.hydra_config import HydraConfig

        out_dir = HydraConfig.get().runtime.output_dir
    tcfg = TrainerConfig.from_any(cfg.trainer)
    prepare_out_dir(out_dir, tcfg.resume, tcfg.overwrite, is_main=dist_env().rank == 0)
    setup = instantiate(cfg.task, _convert_="all")
    init_from = cfg.get("init_from")
    if init_from == "auto":  # the data's choice (e.g. the recording's field of view)
        init_from = setup.init_from
    if init_from:
        init_weights(setup.task, init_from)
    trainer = Trainer(
        tcfg,
        setup.task,
        setup.train_set,
        setup.val_set,
        out_dir=Path(out_dir),
        collate_fn=setup.collate_fn,
        config=OmegaConf.to_container(cfg, resolve=True),
    )
    summary = {**trainer.fit(), "init_from": str(init_from) if init_from else None}
    if trainer.is_main:
        report = {"task": setup.task.model_name, "out_dir": str(out_dir), **summary}
        print(json.dumps(report, indent=2))
    return summary
