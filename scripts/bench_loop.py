"""Per-query time of the loop detectors against a large keyframe database, in one run.

    python scripts/bench_loop.py                     # 5000 keyframes, lcnet/scancontext/mapclosures
    python scripts/bench_loop.py db_sizes=[500,5000] loops=[lcnet,scancontext]

See :mod:`dlc.eval.loop_benchmark` and ``configs/bench_loop.yaml``.
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.loop_benchmark import run

if __name__ == "__main__":
    script_main("bench_loop", run)
