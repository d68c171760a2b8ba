"""Train a dlc network: ``python train.py <task> [hydra overrides]``.

The first word picks the task (``denoise`` -> D-Net, ``loopnet`` -> LC-Net); its config lives
in ``configs/train/<task>/train.yaml`` and the shared ``configs/`` root is on the Hydra search
path, so shared groups (``trainer``, ``dataset``, ``sensor``, ``geometry``) compose too.
Examples::

    python train.py denoise                                   # default CPU profile
    python train.py denoise experiment=paper                  # the paper's schedule
    python train.py denoise -m loss=full,no_geo,no_rep,no_normal   # loss ablation sweep
    python train.py denoise out_dir=runs/dnet resume=true     # continue a run
    torchrun --nproc_per_node=2 train.py denoise trainer=ddp  # DDP (gloo on CPU)
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
CONFIGS = ROOT / "configs"

#: task name -> "module:function"; the function takes the composed config and returns a
#: dlc.train.TaskSetup (task, train_set, val_set, collate_fn).
TASKS: dict[str, str] = {
    "denoise": "dlc.train.denoise_task:make_denoise_task",
    "loopnet": "dlc.loop.train_task:make_loopnet_task",
}


def _usage() -> str:
    return f"usage: python train.py {{{'|'.join(sorted(TASKS))}}} [hydra overrides]"


def run_task(task_name: str, cfg) -> dict:
    """Build the task from ``cfg`` and train it in the Hydra run directory."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from dlc.train import Trainer

    module, func = TASKS[task_name].split(":")
    setup = getattr(importlib.import_module(module), func)(cfg)
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    trainer_cfg = OmegaConf.to_container(cfg.trainer, resolve=True)
    if cfg.get("resume") is not None:
        trainer_cfg["resume"] = bool(cfg.resume)
    trainer = Trainer(
        trainer_cfg,
        setup.task,
        setup.train_set,
        setup.val_set,
        out_dir=out_dir,
        collate_fn=setup.collate_fn,
        config=OmegaConf.to_container(cfg, resolve=True),
    )
    summary = trainer.fit()
    if trainer.is_main:
        print(json.dumps({"task": task_name, "out_dir": str(out_dir), **summary}, indent=2))
    return summary


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in TASKS:
        sys.exit(_usage() if not argv else f"unknown task {argv[0]!r}. {_usage()}")
    task_name = argv.pop(0)
    config_dir = CONFIGS / "train" / task_name
    if not (config_dir / "train.yaml").is_file():
        sys.exit(f"{config_dir / 'train.yaml'} does not exist")

    import hydra

    # The shared configs/ root joins the search path; the task's own dir is primary.
    sys.argv = [sys.argv[0], *argv, f"hydra.searchpath=[file://{CONFIGS}]"]

    @hydra.main(config_path=str(config_dir), config_name="train", version_base="1.3")
    def _run(cfg) -> None:
        run_task(task_name, cfg)

    _run()


if __name__ == "__main__":
    main()
