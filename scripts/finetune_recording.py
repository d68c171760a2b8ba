"""Fine-tune LC-Net on your own recording with poses, and choose its thresholds there.

    python scripts/finetune_recording.py dataset=generic dataset.path=SCANS \
        dataset.poses=POSES.txt dataset.times=TIMES.txt
    python scripts/finetune_recording.py dataset=rosbag dataset.path=REC.bag dataset.poses=TUM.txt

Composes ``configs/train/loopnet/train.yaml`` with ``experiment=finetune_recording`` (every
``train.py loopnet`` override works: ``trainer.epochs=``, ``data.val_fraction=``,
``init_from=``, ``out_dir=``, ...). Trains from the shipped checkpoint for the sensor's field of
view on the recording's training part, scores the shipped and the fine-tuned LC-Net on the
held-back part, chooses the verification thresholds and D-Net's operating point there, and
writes ``lc_net.pt``, ``results.md`` and ``results.json`` into ``out_dir`` (never into
``checkpoints/``). The job is dlc.eval.finetune_recording.finetune_recording.
"""

from __future__ import annotations

import sys

from dlc.cli import reported, script_main
from dlc.config_path import config_dir


def main(argv: list[str] | None = None) -> None:
    """``argv``: Hydra overrides (default ``sys.argv[1:]``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with reported():
        root = config_dir()
    from dlc.eval.finetune_recording import check_config, finetune_recording

    overrides = ["experiment=finetune_recording", *argv, f"hydra.searchpath=[file://{root}]"]
    script_main("train", finetune_recording, config_path=root / "train" / "loopnet",
                argv=overrides, check_cfg=check_config)  # fmt: skip


if __name__ == "__main__":
    main()
