"""ROS 1 bags and ROS 2 bags (sqlite3 or MCAP) as a :class:`Sequence` (``dataset=rosbag``).

``path``: a ROS 1 ``.bag`` file or a ROS 2 bag folder (``metadata.yaml`` beside ``.db3`` or
``.mcap`` files, or a file inside it), read with rosbags' ``AnyReader``. ``topic``: a
``sensor_msgs/PointCloud2`` topic, optional when the bag has exactly one.

Frames: one per message, in header-stamp order; ``times`` are seconds since the first frame's
``header.stamp`` (sec + nanosec), whose value in the bag's clock is ``meta["start_time_ns"]``.
Points: x, y, z (metres, the header's frame_id) and ``intensity`` (else ``reflectivity``, else
zeros), any PointField datatype, offset, ``point_step``, ``row_step``, ``is_bigendian`` and
``height x width``. Intensity follows :mod:`dlc.io.intensity`: ``intensity_scale`` (``auto``, 1,
255, 65535) is resolved once from the first frame, kept in ``meta["intensity_scale"]``. Rows
with NaN/inf are dropped with their per-point times (``nonfinite="drop"``, the default:
organised clouds mark missing returns with NaN) or stop the run (``"raise"``).

Per-point time: the first of ``t``, ``time``, ``timestamp``, ``offset_time`` in the cloud (or the
field ``time_field`` names; ``none`` ignores them) becomes ``Frame.timestamps``, float64 seconds
relative to the frame's header stamp; its unit and reference are decided once from the first
frame (:mod:`dlc.io.point_time`, against the header stamp) and kept in ``meta["point_time"]``.

Ground truth (optional): ``poses``, a LiDAR-frame pose file (world_T_lidar): KITTI ``3x4`` rows,
one per frame, or TUM ``t x y z qx qy qz qw`` (``poses_format=auto``: 12 or 8 columns). TUM rows
are matched to frames by nearest time (the bag's clock, or seconds since the first frame when
the file's times do not overlap the bag's) within ``poses_max_dt_s``.

Streaming: opening reads the header stamps from the raw messages and decodes the first cloud
only; ``load_frame(i)`` decodes message i from a reader kept open (``close()``; copies reopen).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import apsw
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import ReaderError as Ros2ReaderError
from rosbags.typesys import Stores, get_typestore

from dlc.errors import DataError
from dlc.io.frame import Frame, Sequence
from dlc.io.generic import read_tum_poses
from dlc.io.intensity import normalise_intensity, resolve_intensity_scale
from dlc.io.kitti import read_pose_matrix_file
from dlc.io.point_time import TIME_FIELDS, PointTimeRule, detect_point_time
from dlc.io.validation import POSES_FORMATS, check_choice, check_count, check_scan, finite_rows

POINTCLOUD2 = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
INTENSITY_FIELDS = ("intensity", "reflectivity")
#: sensor_msgs/PointField datatypes (INT8 .. FLOAT64) as numpy type codes
DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
#: what a truncated or corrupt bag raises inside rosbags and its storage back ends (a corrupt
#: definition or size field surfaces as KeyError, AssertionError or MemoryError)
ROSBAGS_ERRORS = (AnyReaderError, Ros1ReaderError, Ros2ReaderError, apsw.Error)
LOW_LEVEL_ERRORS = (OSError, EOFError, struct.error, ValueError, KeyError, AssertionError)
BAG_ERRORS = (*ROSBAGS_ERRORS, *LOW_LEVEL_ERRORS, MemoryError)
REPAIR_HINT = (
    "the bag is truncated or corrupt: re-index it (`rosbag reindex` for ROS 1,"
    " `ros2 bag reindex FOLDER` for ROS 2) or record it again"
)


def header_stamp_ns(raw: bytes, ros2: bool) -> int:
    """``header.stamp`` (ns) of a serialised message that starts with a std_msgs/Header.

    ROS 1: uint32 seq, then uint32 sec, uint32 nsec (little-endian). ROS 2 CDR: a 4-byte
    encapsulation header (byte 1 odd: little-endian), then int32 sec, uint32 nanosec.
    """
    fmt = ("<iI" if raw[1] & 1 else ">iI") if ros2 else "<II"
    sec, nsec = struct.unpack_from(fmt, raw, 4)
    return sec * 10**9 + nsec


def cloud_array(msg, names: list[str], path: Path, where: str) -> np.ndarray:
    """The ``names`` fields of a PointCloud2 message as a structured array ``(H * W,)``."""
    fields = {f.name: f for f in msg.fields}
    endian = ">" if msg.is_bigendian else "<"
    formats, offsets = [], []
    for name in names:
        field = fields[name]
        if field.datatype not in DATATYPES:
            raise DataError(path, f"{where}: field {name!r} has unknown datatype {field.datatype}")
        formats.append(endian + DATATYPES[field.datatype])
        offsets.append(field.offset)
        if field.offset + np.dtype(formats[-1]).itemsize > msg.point_step:
            raise DataError(path, f"{where}: field {name!r} ends past point_step {msg.point_step}")
    dtype = np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step}
    )
    data = np.asarray(msg.data, dtype=np.uint8)
    row = msg.width * msg.point_step
    need = msg.row_step * max(msg.height - 1, 0) + row
    if msg.row_step < row or len(data) < need:
        raise DataError(
            path,
            f"{where}: {len(data)} data bytes, but height {msg.height} x row_step {msg.row_step}"
            f" (width {msg.width} x point_step {msg.point_step}) needs {need}",
        )
    if msg.row_step != row:  # rows padded: keep the first width points of each
        data = np.concatenate([data[r * msg.row_step :][:row] for r in range(msg.height)])
    return np.frombuffer(data, dtype=dtype, count=msg.height * msg.width)


@contextmanager
def bag_errors(path: Path, doing: str) -> Iterator[None]:
    """What rosbags raises on a broken bag becomes one :class:`DataError` naming ``path``."""
    try:
        yield
    except BAG_ERRORS as err:
        detail = " ".join(str(err).split())[:160]  # one line: rosbags may quote a definition
        raise DataError(path, f"{doing} ({type(err).__name__}: {detail}); {REPAIR_HINT}") from None


def bag_location(path: Path) -> Path:
    """What AnyReader opens for ``path``: a ``.bag`` file or a ROS 2 bag folder."""
    if not path.exists():
        raise DataError(path, "ROS bag does not exist (set dataset.path)")
    if path.is_file() and path.suffix in (".db3", ".mcap"):
        path = path.parent  # a storage file of a ROS 2 bag: the bag is its folder
    elif path.is_file() and path.suffix != ".bag":
        raise DataError(path, "not a ROS bag: expected a ROS 1 .bag file or a ROS 2 bag folder")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise DataError(
            path, f"no metadata.yaml: not a ROS 2 bag folder (`ros2 bag reindex {path}` makes one)"
        )
    return path


def pick_topic(topics: dict, wanted: str | None, path: Path) -> str:
    """The PointCloud2 topic to read: ``wanted``, or the bag's only one."""
    clouds = sorted(name for name, info in topics.items() if info.msgtype in POINTCLOUD2)
    listed = ", ".join(clouds) if clouds else "none"
    if wanted is None:
        if len(clouds) == 1:
            return clouds[0]
        if not clouds:
            every = ", ".join(f"{name} ({info.msgtype})" for name, info in sorted(topics.items()))
            raise DataError(path, f"no sensor_msgs/PointCloud2 topic (topics: {every or 'none'})")
        raise DataError(
            path, f"{len(clouds)} PointCloud2 topics: {listed}; choose one with dataset.topic=..."
        )
    if wanted not in topics and f"/{wanted}" in topics:
        wanted = f"/{wanted}"
    if wanted not in topics:
        raise DataError(
            path, f"no topic {wanted!r} (PointCloud2 topics: {listed}); fix dataset.topic"
        )
    if topics[wanted].msgtype not in POINTCLOUD2:
        raise DataError(
            path,
            f"topic {wanted!r} is {topics[wanted].msgtype}, not sensor_msgs/PointCloud2"
            f" (PointCloud2 topics: {listed}); fix dataset.topic",
        )
    return wanted


def pose_file_format(path: Path) -> str:
    """``kitti`` or ``tum``, from the column count (12 or 8) of the first data line."""
    if not path.is_file():
        raise DataError(path, "pose file does not exist (set dataset.poses)")
    for line in path.read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            columns = len(line.split())
            if columns in (8, 12):
                return "tum" if columns == 8 else "kitti"
            raise DataError(path, f"{columns} columns: a KITTI pose file has 12, a TUM one 8")
    raise DataError(path, "pose file is empty")


def nearest_poses(
    path: Path, stamps: np.ndarray, poses: np.ndarray, times: np.ndarray, max_dt: float
) -> np.ndarray:
    """``poses`` at their ``stamps`` (s) nearest to each of ``times`` (s), within ``max_dt``."""
    order = np.argsort(stamps, kind="stable")
    stamps, poses = stamps[order], poses[order]
    last = len(stamps) - 1
    right = np.searchsorted(stamps, times).clip(0, last)
    left = (right - 1).clip(0, last)
    best = np.where(np.abs(stamps[left] - times) <= np.abs(stamps[right] - times), left, right)
    gap = np.abs(stamps[best] - times)
    bad = np.flatnonzero(gap > max_dt)
    if len(bad):
        i = int(bad[0])
        raise DataError(
            path,
            f"no pose within dataset.poses_max_dt_s={max_dt} s of frame {i} (nearest"
            f" {gap[i]:.3f} s away; {len(bad)} frames without a pose): TUM times must be in the"
            " bag's clock (header stamps) or seconds since the first frame",
        )
    return poses[best]


class RosbagSequence(Sequence):
    """PointCloud2 messages of one topic of a ROS 1 or ROS 2 bag (see the module docstring).

    Args:
        path: ROS 1 ``.bag`` file or ROS 2 bag folder (sqlite3 or MCAP).
        topic: PointCloud2 topic; None picks the bag's only one.
        poses: optional KITTI or TUM pose file in the LiDAR frame (world_T_lidar).
        poses_format: ``auto`` (by column count), ``kitti`` or ``tum``.
        poses_max_dt_s: largest gap (s) between a frame's stamp and its TUM pose.
        intensity_scale: the sensor's raw intensity scale (1, 255, 65535) or ``auto``.
        time_field: per-point time field name, ``auto`` or ``none``.
        nonfinite: ``"drop"`` rows with NaN/inf (with their times, the default) or
            ``"raise"``.
        reading: the other reading settings, the keywords of
            :meth:`dlc.io.frame.Sequence._take_reading` (``allow_empty``, ...).
    """

    def __init__(
        self,
        path: str | Path,
        topic: str | None = None,
        poses: str | Path | None = None,
        *,
        poses_format: str = "auto",
        poses_max_dt_s: float = 0.05,
        intensity_scale: float | int | str = "auto",
        time_field: str | None = "auto",
        nonfinite: str = "drop",
        **reading: Any,
    ):
        self._take_reading(nonfinite=nonfinite, **reading)
        check_choice("dataset.poses_format", poses_format, POSES_FORMATS)
        self.path = bag_location(Path(path).expanduser())
        self.name = self.path.stem if self.path.suffix == ".bag" else self.path.name
        self.imu = self.gps = None
        self._reader: AnyReader | None = None
        with bag_errors(self.path, "cannot open"):
            topics = self._open().topics
        self.topic = pick_topic(topics, topic, self.path)
        self._index()
        self.times = (self.stamps_ns - self.stamps_ns[0]) * 1e-9
        first = self._message(0)
        self.point_time = self._time_rule(first, time_field)
        fields = self._fields(first)
        sample = np.zeros(0, dtype=np.float32)
        if len(fields) == 4:
            sample = cloud_array(first, fields[3:], self.path, self._where(0))[fields[3]]
        self.intensity_scale = resolve_intensity_scale(intensity_scale, sample)
        ros1, mcap = self.path.suffix == ".bag", any(self.path.glob("*.mcap"))
        self.meta = {
            "source": "rosbag",
            "storage": "rosbag1" if ros1 else ("mcap" if mcap else "sqlite3"),
            "topic": self.topic,
            "frame_id": first.header.frame_id,
            "start_time_ns": int(self.stamps_ns[0]),
            "intensity_scale": self.intensity_scale,
            "point_time": None if self.point_time is None else self.point_time.describe(),
        }
        self.poses = None
        if poses is not None:
            self.poses = self._ground_truth(Path(poses).expanduser(), poses_format, poses_max_dt_s)

    def _open(self) -> AnyReader:
        if self._reader is None or self._pid != os.getpid():  # not open yet, or a forked copy
            reader = AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            reader.open()
            self._reader, self._pid = reader, os.getpid()
        return self._reader

    def close(self) -> None:
        """Close the bag (a later frame access opens it again)."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_reader": None}

    def _connections(self) -> list:
        return [c for c in self._open().connections if c.topic == self.topic]

    def _index(self) -> None:
        """Log time, rank among equal log times and header stamp (ns) of every message."""
        log, rank, stamps = [], [], []
        with bag_errors(self.path, "cannot index"):
            reader = self._open()
            for _, log_ns, raw in reader.messages(connections=self._connections()):
                rank.append(rank[-1] + 1 if log and log[-1] == log_ns else 0)
                log.append(log_ns)
                stamps.append(header_stamp_ns(raw, reader.is2))
        if not log:
            raise DataError(self.path, f"topic {self.topic!r} has no messages")
        order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
        self._log_ns = np.asarray(log, dtype=np.int64)[order]
        self._rank = np.asarray(rank, dtype=np.int64)[order]
        self.stamps_ns = np.asarray(stamps, dtype=np.int64)[order]

    def _where(self, index: int) -> str:
        return f"{self.topic} message {index} (stamp {int(self.stamps_ns[index])} ns)"

    def _message(self, index: int):
        """The decoded PointCloud2 message of frame ``index``."""
        log_ns, rank = int(self._log_ns[index]), int(self._rank[index])
        with bag_errors(self.path, f"cannot read {self._where(index)}"):
            reader = self._open()
            found = reader.messages(self._connections(), start=log_ns, stop=log_ns + 1)
            for k, (connection, _, raw) in enumerate(found):
                if k == rank:
                    msg = reader.deserialize(raw, connection.msgtype)
                    break
            else:
                raise DataError(
                    self.path, f"{self._where(index)} vanished since the bag was opened"
                )
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        if stamp != self.stamps_ns[index]:
            raise DataError(self.path, f"{self._where(index)}: decoded header stamp {stamp} ns")
        return msg

    def _fields(self, msg) -> list[str]:
        """x, y, z and the intensity field (when the cloud has one) of ``msg``."""
        names = {f.name for f in msg.fields}
        missing = [axis for axis in "xyz" if axis not in names]
        if missing:
            raise DataError(
                self.path, f"{self.topic}: PointCloud2 without field(s) {missing} (has {names})"
            )
        return ["x", "y", "z", *[n for n in INTENSITY_FIELDS if n in names][:1]]

    def _time_rule(self, first, setting: str | None) -> PointTimeRule | None:
        names = [f.name for f in first.fields]
        field = next((n for n in TIME_FIELDS if n in names), None) if setting == "auto" else setting
        if field is None or field == "none":
            return None
        if field not in names:
            raise DataError(
                self.path,
                f"{self.topic} has no field {field!r} (fields: {names}); fix"
                " dataset.time_field (auto or none)",
            )
        values = cloud_array(first, [field], self.path, self._where(0))[field]
        return detect_point_time(values, field, int(self.stamps_ns[0]), self.path, self.topic)

    def frame_path(self, index: int) -> Path:
        return self.path

    def load_frame(self, index: int) -> Frame:
        msg = self._message(index)
        fields = self._fields(msg)
        names = fields + ([self.point_time.field] if self.point_time else [])
        if self.point_time and self.point_time.field not in {f.name for f in msg.fields}:
            raise DataError(self.path, f"{self._where(index)} has no {self.point_time.field!r}")
        cloud = cloud_array(msg, list(dict.fromkeys(names)), self.path, self._where(index))
        raw = np.zeros((len(cloud), 4), dtype=np.float32)
        for column, name in enumerate(fields):
            raw[:, column] = cloud[name]
        stamps = None
        if self.point_time is not None:
            stamps = self.point_time.offsets(
                cloud[self.point_time.field], int(self.stamps_ns[index])
            )
        if self.nonfinite == "drop":
            keep = finite_rows(raw) if stamps is None else finite_rows(raw) & np.isfinite(stamps)
            if not keep.all():
                raw = raw[keep]
                stamps = None if stamps is None else stamps[keep]
        points = check_scan(raw, self.path, nonfinite=self.nonfinite, allow_empty=self.allow_empty)
        points = normalise_intensity(points, self.intensity_scale)
        return Frame(index=index, time=float(self.times[index]), points=points, timestamps=stamps)

    def _ground_truth(self, path: Path, fmt: str, max_dt: float) -> np.ndarray:
        if fmt == "auto":
            fmt = pose_file_format(path)
        if fmt == "kitti":
            poses = read_pose_matrix_file(path)
            check_count(path, "pose file", len(poses), len(self), "frames")
            return poses
        stamps, poses = read_tum_poses(path)
        bag_s = self.stamps_ns * 1e-9
        overlap = stamps.max() >= bag_s[0] - max_dt and stamps.min() <= bag_s[-1] + max_dt
        return nearest_poses(path, stamps, poses, bag_s if overlap else self.times, max_dt)

    def __repr__(self) -> str:
        gt = "with" if self.poses is not None else "without"
        return f"RosbagSequence({self.path} {self.topic}, {len(self)} frames, {gt} poses)"
