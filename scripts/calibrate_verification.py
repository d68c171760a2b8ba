"""Choose loop-verification thresholds (fitness, structure fitness) on validation runs.

    python scripts/calibrate_verification.py runs=[outputs/calib/19] \
        dataset.root=datasets/synthetic_loop

Reads ``loops.csv`` of ``pipeline=full`` runs made with permissive verification, labels every
verified candidate true / false by the ground-truth distance of its keyframes, and grid-searches
the pair of thresholds that accepts the most true candidates with at most ``max_false`` false
ones. Prints the distributions and the choice; writes ``calibration.json``. The job is
dlc.eval.slam_loops.calibrate_verification.
"""

from __future__ import annotations

from dlc.cli import script_main
from dlc.eval.slam_loops import calibrate_verification

if __name__ == "__main__":
    script_main("calibrate_verification", calibrate_verification)
