"""Trailing context of loop descriptions (dlc.loop.context) and its use by the detectors."""

from __future__ import annotations

import numpy as np
import pytest

from dlc.errors import ConfigError
from dlc.geometry.se3 import make_pose, rotz
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate, LoopDetector
from dlc.loop.context import (
    NARROW_FOV_CONTEXT_M,
    TrailingContext,
    context_decision,
    horizontal_coverage_deg,
    resolve_context_m,
    with_context,
)
from dlc.loop.scancontext import ScanContextDetector


def _wedge(fov_deg: float, n: int = 4000, r: float = 10.0, seed: int = 0) -> np.ndarray:
    """Points at range ``r`` spread over ``fov_deg`` of azimuth around +x, intensity 0.5."""
    rng = np.random.default_rng(seed)
    az = np.deg2rad(rng.uniform(-fov_deg / 2, fov_deg / 2, n))
    z = rng.uniform(-1.0, 1.0, n)
    return np.stack([r * np.cos(az), r * np.sin(az), z, np.full(n, 0.5)], 1).astype(np.float32)


def test_horizontal_coverage_counts_one_degree_bins():
    assert horizontal_coverage_deg(_wedge(360.0)) == 360.0
    assert 69.0 <= horizontal_coverage_deg(_wedge(70.0)) <= 71.0
    # points on the z axis (no azimuth) and empty clouds cover nothing
    assert horizontal_coverage_deg(np.array([[0.0, 0.0, 5.0]])) == 0.0
    assert horizontal_coverage_deg(np.zeros((0, 4))) == 0.0


def test_resolve_context_by_field_of_view():
    assert resolve_context_m("auto", {"fov_h_deg": 70.4}) == NARROW_FOV_CONTEXT_M
    assert resolve_context_m("auto", {"fov_h_deg": 360.0}) == 0.0
    # no fov_h_deg (360 deg spinning sensors' configs): undecided until a cloud is seen
    assert resolve_context_m("auto", {"name": "hdl64"}) is None
    assert resolve_context_m("auto", {"name": "x"}, _wedge(360.0)) == 0.0
    assert resolve_context_m("auto", "auto", _wedge(90.0)) == NARROW_FOV_CONTEXT_M
    assert resolve_context_m(12, {"fov_h_deg": 70.4}) == 12.0
    assert resolve_context_m("20", None) == 20.0
    assert resolve_context_m(None) == 0.0
    with pytest.raises(ConfigError, match="number of metres or auto"):
        resolve_context_m("wide")
    with pytest.raises(ConfigError, match=">= 0"):
        resolve_context_m(-1.0)


def test_context_decision_in_words():
    assert context_decision({"fov_h_deg": 70.4}, _wedge(360.0)) == (
        "40 m of trailing keyframes: horizontal field of view 70 deg (sensor config) < 180 deg"
    )
    assert context_decision({"name": "x"}, _wedge(360.0)) == (
        "none, each keyframe alone: horizontal field of view 360 deg (measured on the first scan)"
    )


def _along_x(x: float, yaw: float = 0.0) -> np.ndarray:
    return make_pose(rotz(yaw), np.array([x, 0.0, 0.0]))


def test_trailing_context_keeps_the_last_metres_in_the_keyframe_frame():
    one = np.array([[1.0, 0.0, 0.0, 0.7]], np.float32)  # 1 m ahead of its keyframe
    ctx = TrailingContext(30.0, voxel_m=0.1)
    for x in (0.0, 10.0, 20.0):
        ctx.push(one, _along_x(x), x)
    out = ctx.describe(one, _along_x(45.0), 45.0)
    # the keyframes at 20 m (25 m back) stay, those at 0 and 10 m (45, 35 m back) are dropped;
    # world x = 21 seen from x = 45 is 24 m behind; intensities pass through
    np.testing.assert_allclose(np.sort(out[:, 0]), [-24.0, 1.0], atol=1e-5)
    np.testing.assert_allclose(out[:, 3], 0.7)
    # a keyframe turned by 180 deg sees the same point ahead of it
    turned = ctx.describe(one, _along_x(45.0, np.pi), 45.0)
    np.testing.assert_allclose(np.sort(turned[:, 0]), [1.0, 24.0], atol=1e-5)


def test_trailing_context_off_returns_the_cloud_itself():
    pts = _wedge(70.0)
    ctx = TrailingContext(0.0)
    ctx.push(pts, _along_x(0.0), 0.0)
    assert ctx.describe(pts, _along_x(2.0), 2.0) is pts
    described = with_context([pts, pts], np.stack([_along_x(0), _along_x(2)]), [0.0, 2.0], 0.0)
    assert described[1] is pts


def test_with_context_matches_the_streaming_descriptions():
    clouds = [_wedge(70.0, n=500, seed=i) for i in range(5)]
    poses = np.stack([_along_x(2.0 * i) for i in range(5)])
    travelled = 2.0 * np.arange(5)
    batch = with_context(clouds, poses, travelled, 5.0)
    ctx = TrailingContext(5.0)
    for cloud, pose, t, expected in zip(clouds, poses, travelled, batch, strict=True):
        np.testing.assert_array_equal(ctx.describe(cloud, pose, t), expected)
        ctx.push(cloud, pose, t)
    # 5 m back at 2 m spacing: keyframe 4 merges 2 and 3 (4 and 2 m back), not 1 (6 m back)
    assert np.min(batch[4][:, 0]) < -2.0 + np.min(clouds[3][:, 0]) + 1e-3


def test_detector_describes_narrow_fov_keyframes_with_their_trail():
    sensor = {"name": "livox_avia", "fov_h_deg": 70.4}
    common = dict(min_time_gap_s=0.0, min_travelled_m=0.0, context_m="auto")
    narrow = ScanContextDetector(sensor=sensor, **common)
    wide = ScanContextDetector(sensor={"name": "hdl64"}, **common)
    assert narrow.context_m == NARROW_FOV_CONTEXT_M
    kfs = [
        Keyframe.of_cloud(i, _along_x(2.0 * i), _wedge(70.0, seed=i), time=float(i))
        for i in range(4)
    ]
    for kf in kfs[:3]:
        narrow.add(kf)
        wide.add(kf)
    own = kfs[3].cloud()
    described = narrow.described_cloud(kfs[3])
    assert len(described) > len(np.unique(np.floor(own[:, :3] / 0.25), axis=0))
    assert described[:, 0].min() < own[:, 0].min() - 3.0  # points from keyframes behind
    # a 360 deg sensor config without fov_h_deg decides on the first cloud: a 70 deg wedge
    assert wide.context_m == NARROW_FOV_CONTEXT_M
    full = ScanContextDetector(sensor={"name": "hdl64"}, context_m="auto")
    full.add(Keyframe.of_cloud(0, _along_x(0.0), _wedge(360.0)))
    assert full.context_m == 0.0
    kf = Keyframe.of_cloud(1, _along_x(2.0), _wedge(360.0, seed=1))
    assert np.array_equal(full.described_cloud(kf), kf.cloud())
    assert ScanContextDetector(sensor=sensor).context_m == 0.0  # the default: keyframes alone


def test_a_new_keyframe_object_is_described_anew_even_with_the_same_id():
    """query(kf) then add(kf) merge once; another cloud under the same id (a turned copy of a
    query, as the LC-Net notebook makes) is merged again, never served the cached one."""
    det = ScanContextDetector(sensor={"fov_h_deg": 70.4}, context_m="auto")
    det.add(Keyframe.of_cloud(0, _along_x(0.0), _wedge(70.0, seed=0)))
    kf = Keyframe.of_cloud(1, _along_x(2.0), _wedge(70.0, seed=1), time=1.0)
    assert det.described_cloud(kf) is det.described_cloud(kf)
    turned = Keyframe.of_cloud(1, _along_x(2.0), _wedge(70.0, seed=2), time=1.0)
    assert not np.array_equal(det.described_cloud(turned), det.described_cloud(kf))


class _Recorder(LoopDetector):
    """Answers each query with the searchable entry whose cloud has the most points within
    0.5 m of the query's; records what each description path was given."""

    name = "recorder"
    searches_within = True

    def __init__(self, **kw):
        super().__init__(min_time_gap_s=0.0, min_travelled_m=8.0, **kw)
        self.clouds, self.start_clouds, self.calls = [], [], []

    def _add(self, kf_id, points):
        self.clouds.append(points)

    def _add_empty(self, kf_id):
        self.clouds.append(None)

    def _add_start(self, kf_id, points):
        self.start_clouds.append(points)

    def _answer(self, store, points, n, within, path):
        from scipy.spatial import cKDTree

        positions = range(n) if within is None else [int(p) for p in within if p < n]
        self.calls.append((path, len(points), n, None if within is None else positions))
        tree = cKDTree(points[:, :3])
        score = {}
        for p in positions:
            if store[p] is not None:
                near, _ = tree.query(store[p][:, :3], distance_upper_bound=0.5)
                score[p] = float(np.mean(np.isfinite(near)))
        return [LoopCandidate(self.ids[p], s, 0.0) for p, s in score.items()]

    def _query(self, kf_id, points, k, n_searchable, within=None):
        return self._answer(self.clouds, points, n_searchable, within, "described")

    def _query_start(self, kf_id, points, k, n_start, within=None):
        return self._answer(self.start_clouds, points, n_start, within, "alone")


def _street(x: float) -> np.ndarray:
    """A keyframe's own cloud: a wall segment unique to its position along x."""
    rng = np.random.default_rng(int(x * 10))
    pts = np.column_stack([rng.uniform(-1, 1, 300), np.full(300, 3.0 + x / 2),
                           rng.uniform(0, 2, 300), np.full(300, 0.5)])  # fmt: skip
    return pts.astype(np.float32)


def test_start_keyframes_are_described_alone_and_matched_alone():
    """start_alone: keyframes of the first context_m metres get an alone description; a
    query is matched by its described cloud against every entry and alone against those,
    and the better answer per keyframe is kept."""
    det = _Recorder(context_m=10.0, start_alone=True)
    xs = [0.0, 4.0, 8.0, 12.0, 16.0, 20.0]
    for i, x in enumerate(xs):
        det.add(Keyframe.of_cloud(i, _along_x(x), _street(x), i, float(i)))
    # entries at 0, 4 and 8 m travelled: less than 10 m of trail; 12 m and on: not
    assert len(det.start_clouds) == 3 and len(det.clouds) == 6
    np.testing.assert_array_equal(det.start_clouds[1], _street(4.0))  # its own cloud only
    assert (det.clouds[1][:, 0] < -2.0).any()  # described with the keyframe 4 m behind it
    back = Keyframe.of_cloud(6, _along_x(4.0), _street(4.0), 6, 6.0)  # back at the start
    found = det.query(back, k=1)
    paths = [c[0] for c in det.calls]
    assert paths == ["described", "alone"]
    assert det.calls[1][1] == len(_street(4.0))  # the query alone
    assert found[0].candidate_id == 1 and found[0].score == pytest.approx(1.0)
    # the caller's gate: only entries 0 and 5 may match, on both paths
    det.calls.clear()
    found = det.query(back, k=1, within=[0, 5])
    assert [c[3] for c in det.calls] == [[0, 5], [0]]
    assert {c.candidate_id for c in found} <= {0, 5}
    off = _Recorder(context_m=10.0, start_alone=False)
    for i, x in enumerate(xs):
        off.add(Keyframe.of_cloud(i, _along_x(x), _street(x), i, float(i)))
    off.query(back, k=1)
    assert off.start_clouds == [] and [c[0] for c in off.calls] == ["described"]


def test_start_alone_needs_a_detector_that_supports_it():
    det = ScanContextDetector(context_m=10.0, start_alone=True)
    with pytest.raises(ConfigError, match="start_alone"):
        det.add(Keyframe.of_cloud(0, np.eye(4), _wedge(360.0), 0, 0.0))
