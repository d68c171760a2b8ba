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

from dlc.cli import fail, reported, script_main
from dlc.config_path import config_dir


def main(argv: list[str] | None = None) -> None:
    """``argv``: the task word and its overrides (default ``sys.argv[1:]``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with reported():
        root = config_dir()
    tasks = sorted(p.parent.name for p in (root / "train").glob("*/train.yaml"))
    usage = f"usage: python train.py {{{'|'.join(tasks)}}} [hydra overrides]"
    if not argv:
        fail(f"no task given: {usage}")
    if argv[0] not in tasks:
        fail(f"unknown task {argv[0]!r}: use one of {', '.join(tasks)} ({usage})")
    task_dir = root / "train" / argv.pop(0)

    from dlc.train.run import train

    # the task's own words plus the shared root, so shared groups compose too
    overrides = [*argv, f"hydra.searchpath=[file://{root}]"]
    script_main("train", train, config_path=task_dir, argv=overrides)


if __name__ == "__main__":
    main()
