"""Register a sequence once, replay it: the ``odometry.replay`` record of the harness's KISS-ICP.

Runs that differ only after the front end (another denoiser, another loop detector, a Denoise-Net
ablation) register the same scans the same way. ``odometry.replay`` lets them share one
registration:

- ``false`` (default): register every scan;
- ``record``: register every scan and save the poses for later runs (``replay_cache``);
- ``true``: replay the saved poses of the same scans and settings when there are, else register
  and save them. A replayed run reports no time per frame: its odometry was not timed.

The record of a sequence (:class:`OdometryRecord`) holds, per registered frame, KISS-ICP's
end-of-sweep world_T_lidar and a fingerprint of the points it was given (count, coordinate
sum). It is keyed (:func:`record_key`) by the KISS-ICP settings, the IMU prior, the scan
correction, KISS-ICP's version and this wrapper's code, and by the sequence's path, frame count
and files (names, sizes, modification times): a sequence written again gets a new record. A
replayed frame whose points do not match its fingerprint stops the run. Replaying still crops
(and deskews) each scan with KISS-ICP's own preprocessing and the motion it would have
predicted, so keyframe local maps are those of a registered run.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from dlc.cache import cache_key, data_digest, file_digest, save_npz_atomic
from dlc.errors import ConfigError, DataError
from dlc.io.frame import Sequence


def replay_mode(setting: Any) -> bool | str:
    """``odometry.replay`` checked: False, ``"record"`` or True (also given as strings)."""
    if isinstance(setting, str):
        setting = {"false": False, "true": True}.get(setting.lower(), setting)
    if setting is None or setting is False:
        return False
    if setting is True or setting == "record":
        return setting
    raise ConfigError(f"odometry.replay={setting!r}: use false, record or true")


def fingerprint(xyz: np.ndarray) -> tuple[float, float]:
    """What a frame's record checks it against: the number of points and the sum of their
    coordinates (float64, metres)."""
    return float(len(xyz)), float(np.asarray(xyz, np.float64).sum())


def record_key(settings: dict, sequence: Sequence) -> str:
    """The record's key: ``settings`` (the front end's KISS-ICP settings, IMU prior, scan
    correction), KISS-ICP's version, the wrapper's code and the sequence's path, frame count
    and files (:func:`dlc.cache.data_digest`)."""
    path = Path(sequence.path)
    return cache_key(
        settings=settings,
        kiss_icp=version("kiss-icp"),
        wrapper=file_digest(Path(__file__).with_name("odometry.py")),
        sequence=str(path.resolve()),
        frames=len(sequence),
        files=data_digest([path]),
    )


@dataclass
class OdometryRecord:
    """The registered poses of one sequence.

    Attributes:
        sweep_poses: ``float64 (T, 4, 4)`` KISS-ICP's world_T_lidar at the end of each frame's
            sweep; NaN for frames that were not registered (unreadable, too few points).
        fingerprints: ``float64 (T, 2)`` :func:`fingerprint` of each registered frame's points.
    """

    sweep_poses: np.ndarray
    fingerprints: np.ndarray

    @classmethod
    def empty(cls, frames: int) -> OdometryRecord:
        """A record of ``frames`` frames, none registered yet."""
        return cls(np.full((frames, 4, 4), np.nan), np.full((frames, 2), np.nan))

    def put(self, index: int, xyz: np.ndarray, sweep_pose: np.ndarray) -> None:
        """Frame ``index`` registered from ``xyz`` to ``sweep_pose``."""
        self.sweep_poses[index] = sweep_pose
        self.fingerprints[index] = fingerprint(xyz)

    def pose(self, index: int, xyz: np.ndarray, path: Path) -> np.ndarray:
        """The recorded sweep pose of frame ``index``, registered from ``xyz``.

        Raises:
            DataError: the frame was not registered when recorded, or from other points (the
                record at ``path`` belongs to other scans).
        """
        recorded = self.fingerprints[index] if index < len(self.fingerprints) else None
        if recorded is None or not np.array_equal(recorded, fingerprint(xyz)):
            raise DataError(
                path,
                f"frame {index} was recorded from other points than this run registers;"
                " delete the file to register the sequence again, or set odometry.replay=false",
            )
        return self.sweep_poses[index].copy()

    def save(self, path: Path) -> None:
        """Write the record to ``path`` (``.npz``, atomically)."""
        save_npz_atomic(path, sweep_poses=self.sweep_poses, fingerprints=self.fingerprints)

    @classmethod
    def load(cls, path: Path, frames: int) -> OdometryRecord | None:
        """The record at ``path`` when there is one of ``frames`` frames, else None."""
        if not path.is_file():
            return None
        try:
            with np.load(path) as data:
                record = cls(data["sweep_poses"], data["fingerprints"])
        except (OSError, KeyError, ValueError):
            return None  # unreadable: registered again and rewritten
        return record if len(record.sweep_poses) == frames else None
