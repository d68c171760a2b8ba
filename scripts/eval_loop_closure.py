"""Loop-closure precision/recall, KITTI style, for every detector x denoiser.

    python scripts/eval_loop_closure.py dataset=kitti dataset.root=ROOT \
        sequences=[00,02,05,08] loops=[lcnet,scancontext,mapclosures] denoisers=[none,dnet]
    python scripts/eval_loop_closure.py dataset=synthetic       # our suite (00/02/05/08/60/70)

``loops=[...]`` and ``denoisers=[...]`` list options of ``configs/loop`` and
``configs/denoiser``; they run in one process (see :mod:`dlc.eval.loop_closure`).
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.loop_closure import evaluate
from dlc.eval.script_config import reject_group_lists

if __name__ == "__main__":
    script_main("eval_loop_closure", evaluate, check_argv=reject_group_lists)
