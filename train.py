"""Train a dlc network: ``python train.py <task> [hydra overrides]``.

The first word picks the config folder ``configs/train/<task>/`` (``denoise`` -> D-Net,
``loopnet`` -> LC-Net); its ``train.yaml`` names the task builder (``task._target_``) and the
shared ``configs/`` root is on the Hydra search path, so shared groups (``trainer``,
``sensor``, ``geometry``) compose too. :func:`dlc.train.run.train` does the rest. Examples::

    python train.py denoise                                   # default CPU profile
    python train.py denoise experiment=paper                  # the paper's schedule
    python train.py denoise -m loss=full,no_geo,no_rep,no_normal   # loss ablation sweep
    python train.py denoise out_dir=runs/dnet resume=true     # continue a run
    torchrun --nproc_per_node=2 train.py denoise trainer=ddp  # DDP (gloo on CPU)
"""

from __future__ import annotations

import sys

from dlc.config_path import config_dir


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    root = config_dir()
    tasks = sorted(p.parent.name for p in (root / "train").glob("*/train.yaml"))
    usage = f"usage: python train.py {{{'|'.join(tasks)}}} [hydra overrides]"
    if not argv or argv[0] not in tasks:
        sys.exit(usage if not argv else f"unknown task {argv[0]!r}. {usage}")
    task_dir = root / "train" / argv.pop(0)

    import hydra

    from dlc.train.run import train

    # hydra.main reads its overrides from sys.argv: the task's own words plus the shared root
    sys.argv = [sys.argv[0], *argv, f"hydra.searchpath=[file://{root}]"]

    @hydra.main(config_path=str(task_dir), config_name="train", version_base="1.3")
    def _run(cfg) -> None:
        train(cfg)

    _run()


if __name__ == "__main__":
    main()
