"""Loop-closure detection: one interface (:class:`LoopDetector`), several detectors
(Scan Context, LC-Net, MapClosures), ground truth from poses and range-image projection."""

from dlc.loop.base import LoopCandidate, LoopDetector, NoLoopDetector
from dlc.loop.range_image import RangeProjection, projection_from_sensor

__all__ = [
    "LoopCandidate",
    "LoopDetector",
    "NoLoopDetector",
    "RangeProjection",
    "projection_from_sensor",
]
