"""Data I/O. Every dataloader returns :class:`Frame` objects through the :class:`Sequence`
interface, whatever the source (KITTI layout, a folder of scans, the simulator's output)."""

from dlc.io.frame import Frame, Sequence
from dlc.io.generic import GenericFolderSequence, read_any_scan
from dlc.io.kitti import KittiSequence, read_poses, read_scan, write_poses, write_scan
from dlc.io.paris import ParisRueMadame, Patch
from dlc.io.rosbag import RosbagSequence

__all__ = [
    "Frame",
    "Sequence",
    "KittiSequence",
    "GenericFolderSequence",
    "ParisRueMadame",
    "RosbagSequence",
    "Patch",
    "read_any_scan",
    "read_scan",
    "write_scan",
    "read_poses",
    "write_poses",
]
