"""Show a run folder in rerun: trajectory vs ground truth, loops, map, keyframe points.

    python scripts/view_run.py out_dir=RUN_DIR            # writes RUN_DIR/run.rrd
    python scripts/view_run.py out_dir=RUN_DIR live=true  # and opens a viewer (with a display)

See :mod:`dlc.eval.viewer` and ``configs/view_run.yaml``.
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.viewer import view_run

if __name__ == "__main__":
    script_main("view_run", view_run)
