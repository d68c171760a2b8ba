"""MapClosures adapter on real KITTI scans: finds the place again and reports our yaw
convention (the candidate's heading in the query frame)."""

import numpy as np
import pytest

from dlc.geometry.se3 import make_pose, rotz, transform_points
from dlc.io.kitti import read_scan
from dlc.keyframes import Keyframe
from dlc.loop.mapclosures import MapClosuresDetector


def test_mapclosures_finds_the_revisit_with_its_yaw(shared_data):
    folder = shared_data / "kitti00_pairs" / "velodyne"
    scans = {i: read_scan(folder / f"{i:06d}.bin") for i in (94, 95, 198, 199)}
    # Keyframes 40 s apart (the poses stay at the origin: no travel criterion here).
    det = MapClosuresDetector(min_time_gap_s=30.0, min_travelled_m=0.0)
    for kid, frame in enumerate((94, 198, 199)):
        det.add(Keyframe.of_cloud(kid, np.eye(4), scans[frame], time=40.0 * kid))
    # Frame 95 (0.47 m after 94), seen by a sensor turned by -30 deg: points rotate by +30 deg.
    yaw = np.radians(30.0)
    query = transform_points(make_pose(rotz(yaw), np.zeros(3)), scans[95])
    found = det.query(Keyframe.of_cloud(10, np.eye(4), query, time=100.0), k=3)
    assert found and found[0].candidate_id == 0
    # query_T_cand ~ rotz(+30 deg): the candidate's heading in the query frame is +30 deg.
    assert found[0].yaw == pytest.approx(yaw, abs=np.radians(3.0))
    # inserted by the query already: only recorded
    det.add(Keyframe.of_cloud(10, np.eye(4), query, time=100.0))
    assert len(det) == 4
