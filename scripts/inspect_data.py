"""Print what the pipeline will assume about a recording before a long run.

    python scripts/inspect_data.py dataset=kitti dataset.root=ROOT dataset.sequence=00
    python scripts/inspect_data.py dataset=generic dataset.path=SCANS sensor=auto

The sensor (beams, vertical field of view, set or inferred), intensity range and scale, scan
rate, points per scan, per-point times, deskew and scan-correction decisions, keyframe spacing,
and warnings on suspicious input; the job is dlc.eval.inspect_data.inspect.
"""

from __future__ import annotations

from dlc.cli import choice, script_main
from dlc.eval.inspect_data import inspect

if __name__ == "__main__":
    script_main("inspect_data", lambda cfg: inspect(cfg, choice("dataset")))
