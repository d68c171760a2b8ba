"""The SLAM stage's parts alone: loop closer, async stage, loops.csv schema, trajectory
bookkeeping and sensor factors, against hand-computed expectations."""

from __future__ import annotations

import dataclasses
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from dlc.errors import ConfigError
from dlc.geometry.se3 import make_pose, rotz
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate
from dlc.slam.async_stage import AsyncStage
from dlc.slam.keyframe_history import KeyframeHistory
from dlc.slam.loop_closer import LoopCloser
from dlc.slam.loop_record import LoopRecord
from dlc.slam.outputs import LOOP_COLUMNS, LoopRow, LoopWriter, read_loops
from dlc.slam.sensor_factors import SensorFactors
from dlc.slam.trajectory import corrected_trajectory, fill_skipped, refill_skipped
from dlc.slam.verification import VerificationResult


def at_x(x: float, yaw: float = 0.0) -> np.ndarray:
    return make_pose(rotz(yaw), [x, 0.0, 0.0])


def keyframe(k: int, x: float, n_points: int = 10) -> Keyframe:
    points = np.zeros((n_points, 4), np.float32)
    points[:, 0] = np.arange(n_points)
    return Keyframe(k, 3 * k, 0.3 * k, at_x(x), local_map=points)


# -- loop closer ---------------------------------------------------------------------------------
class FakeDetector:
    def __init__(self, candidates, sensor=None):
        self.candidates, self.sensor, self.added = candidates, sensor, []
        self.within = "not given"

    def query(self, kf, within=None):
        self.within = within
        return self.candidates

    def add(self, kf):
        self.added.append(kf.id)


class FakeVerifier:
    """Accepts every pair; the measured candidate_T_query is a shift by ``measured_m``
    (default 1 m along y); the query's inliers lie on the map points of ``owner`` (the
    keyframe the loop joins, the real one counts them)."""

    def __init__(self, measured_m=(0.0, 1.0, 0.0), owner=0):
        self.calls = []
        self.measured_m, self.owner = measured_m, owner

    def verify(self, query_points, candidate_map, initial_guess=None, anchors=None,
               owners=None):  # fmt: skip
        self.calls.append((len(query_points), len(candidate_map), initial_guess))
        measured = make_pose(np.eye(3), list(self.measured_m))
        anchor = self.owner if owners is not None and self.owner in owners else 0
        return VerificationResult(True, 0.9, 0.1, measured, "", 0.95, anchor)

    def for_sensor(self, sensor):
        return self

    def prepare(self, candidate_map):
        return candidate_map  # the real one thins it and builds its trees once per candidate


def straight_history(n: int = 6, step_m: float = 2.0) -> KeyframeHistory:
    history = KeyframeHistory()
    for k in range(n):
        history.add(keyframe(k, step_m * k, n_points=10 + k))
    return history


def test_loop_closer_gates_verifies_and_records():
    history = straight_history()  # keyframes 0..5 at x = 0, 2, ..., 10 m; path 10 m from 0 to 5
    query = history.keyframes[5]
    candidates = [LoopCandidate(0, 0.8, np.pi / 2), LoopCandidate(9, 0.9, 0.0),
                  LoopCandidate(1, 0.1, 0.0)]  # fmt: skip
    verifier = FakeVerifier()
    closer = LoopCloser(lambda sensor: FakeDetector(candidates, sensor), verifier,
                        sensor={"rows": 16}, sensor_from_meta=False, min_score=0.5)  # fmt: skip
    closer.start(None)
    assert closer.detector.sensor == {"rows": 16}  # the factory got the sensor
    found = closer.detect(query)

    # estimate = odometry: 10 m apart, gate 5 m + 0.1 x 10 m = 6 m -> rejected unregistered
    records = closer.verify(query, found, history, lambda k: history.odometry_pose[k])
    assert len(records) == 1  # candidate 9 is not a keyframe yet, candidate 1 scores < 0.5
    (gated,) = records
    assert not gated.accepted and np.isnan(gated.fitness) and gated.query_T_candidate is None
    assert gated.reason == "estimated 10.0 m apart, drift gate 6.0 m"
    assert verifier.calls == []

    # a back end that put keyframe 5 within 1 m of keyframe 0: registered
    estimate = {**history.odometry_pose, 5: at_x(1.0)}
    (record,) = closer.verify(query, found, history, estimate.__getitem__)
    n_query, n_map, guess = verifier.calls[0]
    assert n_query == 15 and n_map == 10 + 11 + 12  # keyframes 0, 1, 2 (0 +- 2 that exist)
    np.testing.assert_allclose(guess, make_pose(rotz(-np.pi / 2), np.zeros(3)), atol=1e-12)
    assert record.accepted and (record.query, record.candidate) == (5, 0)
    assert (record.query_frame, record.candidate_frame) == (15, 0)
    assert record.yaw_deg == pytest.approx(90.0) and record.gt_distance_m is None
    np.testing.assert_allclose(record.query_T_candidate[:3, 3], [0.0, -1.0, 0.0])
    constraint = record.constraint()
    assert (constraint.query, constraint.candidate) == (5, 0)
    closer.add(query)
    assert closer.detector.added == [5]


def test_loop_closer_searches_within_the_gate_and_joins_the_nearest_keyframe():
    """The detector is told which keyframes the drift gate lets through; verification starts
    from the detector's yaw and from the estimated relative pose; the loop joins the
    neighbourhood keyframe the query registers nearest to."""
    history = straight_history()  # keyframes 0..5 at x = 0, 2, ..., 10 m
    query = history.keyframes[5]
    verifier = FakeVerifier(measured_m=(4.2, 0.5, 0.0), owner=2)  # the query overlaps 2
    closer = LoopCloser(lambda sensor: FakeDetector([LoopCandidate(0, 0.8, 0.0)]), verifier)
    closer.start(None)
    assert closer.detect(query) == [LoopCandidate(0, 0.8, 0.0)]
    assert closer.detector.within is None  # no estimate: nothing to gate by
    odometry = history.odometry_pose.get
    closer.detect(query, history, odometry)
    # keyframe k is 10 - 2k m away, the gate 5 + 0.1 x (10 - 2k) m: only 3 and 4 pass
    assert closer.detector.within == [3, 4]
    estimate = {**history.odometry_pose, 5: at_x(0.5)}.__getitem__
    closer.detect(query, history, estimate)  # keyframe 5 estimated at x = 0.5 m
    assert closer.detector.within == [0, 1, 2]  # 3: 5.5 m apart, gate 5.4 m
    (record,) = closer.verify(query, [LoopCandidate(0, 0.8, 0.0)], history, estimate)
    (_, _, from_yaw), (_, _, from_odometry) = verifier.calls
    np.testing.assert_allclose(from_yaw, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(from_odometry, at_x(0.5), atol=1e-12)
    assert record.accepted and (record.query, record.candidate) == (5, 2)
    assert record.candidate_frame == 6
    # query_T_2 = (0_T_query)^-1 @ 0_T_2: the query 0.2 m past keyframe 2 and 0.5 m aside
    np.testing.assert_allclose(record.query_T_candidate[:3, 3], [-0.2, -0.5, 0.0], atol=1e-9)

    alone = LoopCloser(lambda sensor: FakeDetector([LoopCandidate(0, 0.8, 0.0)]),
                       FakeVerifier(measured_m=(4.2, 0.5, 0.0), owner=2), join_nearest=False,
                       search_within_gate=False, odometry_guess=False)  # fmt: skip
    alone.start(None)
    alone.detect(query, history, estimate)
    assert alone.detector.within is None
    (record,) = alone.verify(query, [LoopCandidate(0, 0.8, 0.0)], history, estimate)
    assert record.candidate == 0 and len(alone.verifier.calls) == 1


def test_loop_closer_drift_gate_off_and_ground_truth():
    history = straight_history()
    closer = LoopCloser(lambda sensor: FakeDetector([LoopCandidate(0, 1.0, 0.0)]),
                        FakeVerifier(), drift_ratio=None)  # fmt: skip
    gt = np.stack([at_x(0.5 * i) for i in range(16)])  # frame i at x = 0.5 i
    closer.start(SimpleNamespace(poses=gt, meta=None))
    query = history.keyframes[5]
    (record,) = closer.verify(query, closer.detect(query), history, history.odometry_pose.get)
    assert record.accepted  # no gate: 10 m apart but registered
    assert record.gt_distance_m == pytest.approx(7.5)  # frames 15 and 0: 0.5 x 15 m


def test_keyframe_history_path_and_neighbourhood_map():
    history = KeyframeHistory()
    assert history.add(keyframe(0, 0.0)) is None
    rel = history.add(Keyframe(1, 3, 0.3, at_x(3.0, np.pi / 2), local_map=np.ones((4, 4))))
    np.testing.assert_allclose(rel, at_x(3.0, np.pi / 2))
    assert history.path_m == {0: 0.0, 1: 3.0}
    cloud = history.neighbourhood_map(0, 1)
    # keyframe 1's points (1, 1, 1) seen from keyframe 0: rotated 90 deg, shifted 3 m in x
    np.testing.assert_allclose(cloud[10:, :3], [[2.0, 1.0, 1.0]] * 4, atol=1e-6)


# -- async stage ---------------------------------------------------------------------------------
@pytest.mark.parametrize("asynchronous", [True, False])
def test_async_stage_hands_over_copies_in_order_and_joins(asynchronous):
    seen, threads = [], set()

    def work(handover):
        time.sleep(0.01)
        handover.item["value"] *= 10  # the worker changes its copy
        seen.append(handover.item["value"])
        threads.add(threading.current_thread().name)

    stage = AsyncStage(work, lambda d: dict(d), asynchronous, name="test-worker")
    items = [{"value": i} for i in range(5)]
    for item in items:
        stage.submit(item)
    stage.close()
    assert seen == [0, 10, 20, 30, 40]  # every item, in order, done by close()
    assert [item["value"] for item in items] == [0, 1, 2, 3, 4]  # the caller's untouched
    assert threads == ({"test-worker"} if asynchronous else {threading.current_thread().name})


def test_async_stage_reraises_a_worker_error():
    def work(handover):
        raise ValueError(f"bad item {handover.item}")

    stage = AsyncStage(work, lambda x: x, True, name="failing")
    stage.submit(1)
    with pytest.raises(RuntimeError, match="failing worker failed: bad item 1"):
        stage.close()


def test_async_stage_reports_the_backlog():
    gate, waiting = threading.Event(), []

    def work(handover):
        gate.wait()
        waiting.append(handover.waiting)

    stage = AsyncStage(work, lambda x: x, True)
    for i in range(4):
        stage.submit(i)
    threading.Timer(0.2, gate.set).start()  # opens after close() has queued its stop
    stage.close()
    # when the second is taken, the third, fourth and the stop wait behind it
    assert waiting[0] in (0, 1, 2, 3, 4) and waiting[1:] == [3, 2, 1]


# -- loops.csv -----------------------------------------------------------------------------------
def test_loops_csv_schema_round_trips(tmp_path):
    assert [f.name for f in dataclasses.fields(LoopRow)] == LOOP_COLUMNS
    measured = make_pose(rotz(0.1), [1.23456, -2.5, 0.0004])
    accepted = LoopRecord(7, 2, 70, 20, 0.123456789, 12.34567, True, 0.876543, 0.912345,
                          0.0456789, 0.4567891, "", measured, 3.14159)  # fmt: skip
    gated = LoopRecord(8, 3, 80, 30, 0.5, -1.0, False, np.nan, np.nan, np.nan, np.nan,
                       "estimated 9.0 m apart, drift gate 6.0 m")  # fmt: skip
    writer = LoopWriter(tmp_path / "loops.csv")
    writer.write([accepted, gated])
    writer.close()
    assert (tmp_path / "loops.csv").read_text().splitlines()[0] == ",".join(LOOP_COLUMNS)
    a, g = read_loops(tmp_path / "loops.csv")
    assert (a.query, a.candidate, a.query_frame, a.candidate_frame) == (7, 2, 70, 20)
    assert a.accepted and not g.accepted
    assert (a.score, a.yaw_deg, a.fitness, a.structure_fitness, a.rmse_m) == (
        0.123457, 12.346, 0.8765, 0.9123, 0.0457)  # fmt: skip
    assert (a.tx_m, a.ty_m, a.tz_m, a.gt_distance_m) == (1.235, -2.5, 0.0, 3.142)
    assert a.distinctiveness == 0.4568
    assert np.isnan([g.fitness, g.tx_m, g.distinctiveness]).all() and g.gt_distance_m is None
    assert g.reason == "estimated 9.0 m apart, drift gate 6.0 m"
    assert read_loops(tmp_path / "missing.csv") == []
    # a run written before the distinctiveness column reads with NaN there
    lines = (tmp_path / "loops.csv").read_text().splitlines()
    at = LOOP_COLUMNS.index("distinctiveness")
    old = [",".join(c for i, c in enumerate(line.split(",")) if i != at) for line in lines[:2]]
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    (o,) = read_loops(tmp_path / "old.csv")
    assert np.isnan(o.distinctiveness) and o.fitness == a.fitness


# -- trajectory bookkeeping ----------------------------------------------------------------------
def test_fill_skipped_interpolates_holds_and_extrapolates():
    times = np.arange(8) * 0.1
    poses = [at_x(float(i)) if i in (1, 2, 5) else None for i in range(8)]
    skipped = [0, 3, 4, 6, 7]
    fill_skipped(poses, times, [3, 4], 2, 5, skipped)  # between frames 2 and 5
    fill_skipped(poses, times, [0], None, 1, skipped)  # leading: hold frame 1
    fill_skipped(poses, times, [6, 7], 5, None, skipped)  # trailing: frames 2 -> 5 velocity
    x = [p[0, 3] for p in poses]
    np.testing.assert_allclose(x, [1, 1, 2, 3, 4, 5, 6, 7], atol=1e-9)


def test_refill_skipped_matches_the_streamed_fill():
    times = np.arange(6) * 0.1
    poses = [at_x(2.0 * i) for i in range(6)]
    poses[0] = poses[3] = poses[5] = None
    refill_skipped(poses, times, [0, 3, 5])
    np.testing.assert_allclose([p[0, 3] for p in poses], [2, 2, 4, 6, 8, 10], atol=1e-9)


def test_corrected_trajectory_moves_frames_with_their_keyframe():
    poses = [at_x(float(i)) for i in range(5)]
    keyframe_frames = {0: 0, 1: 3}
    odometry = {0: poses[0], 1: poses[3]}
    optimised = {0: poses[0], 1: at_x(3.0, np.pi / 2)}  # keyframe 1 turned 90 deg in place
    out = corrected_trajectory(poses, keyframe_frames, odometry, optimised)
    np.testing.assert_allclose([p[0, 3] for p in out[:3]], [0, 1, 2])
    # frame 4 is 1 m ahead of keyframe 1 in its frame: now 1 m along +y from (3, 0)
    np.testing.assert_allclose(out[4][:3, 3], [3.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(out[3], optimised[1])


# -- sensor factors ------------------------------------------------------------------------------
def test_gps_samples_are_tied_to_the_keyframe_of_their_frame():
    times = np.arange(10) * 0.1
    gps = np.array([[0.0, 0, 0, 0], [0.21, 5, 5, 5], [0.5, 1, 2, 3], [0.83, 9, 9, 9]])
    seq = SimpleNamespace(times=times, gps=gps, imu=None, path="seq")
    poses = [at_x(float(i)) for i in range(10)]
    factors = SensorFactors(gps=True, gps_max_dt_s=0.02, imu=None)
    first = factors.collect(seq, poses, Keyframe(0, 0, 0.0, poses[0]))
    second = factors.collect(seq, poses, Keyframe(1, 6, 0.6, poses[6]))
    assert [p.tolist() for p, _ in first.gps] == [[0, 0, 0]]
    # 0.21 s is 10 ms from frame 2 (kept), 0.5 s is frame 5; 0.83 s belongs to a later keyframe
    assert [p.tolist() for p, _ in second.gps] == [[5, 5, 5], [1, 2, 3]]
    np.testing.assert_allclose([o for _, o in second.gps], [[-4, 0, 0], [-1, 0, 0]])
    with pytest.raises(ConfigError, match="gps.txt"):
        SensorFactors(True, 0.05, None).collect(
            SimpleNamespace(times=times, gps=None, path="seq"), poses, Keyframe(0, 0, 0, poses[0])
        )


class StayingVerifier(FakeVerifier):
    """Accepts every pair where the registration ends where it started (a featureless street:
    ICP does not move along it)."""

    def verify(self, query_points, candidate_map, initial_guess=None, anchors=None,
               owners=None):  # fmt: skip
        self.calls.append((len(query_points), len(candidate_map), initial_guess))
        return VerificationResult(True, 0.98, 0.1, initial_guess, "", 0.97, 0, 0.0)


def test_two_good_alignments_far_apart_are_no_loop():
    """Registrations from the detector's yaw and from the estimate that both fit but end more
    than AMBIGUOUS_M apart: the place repeats along the street, the loop is rejected; when
    the estimate agrees with the detector the loop stands."""
    from dlc.slam.loop_closer import AMBIGUOUS_M

    history = straight_history()
    query = history.keyframes[5]
    closer = LoopCloser(lambda sensor: FakeDetector([]), StayingVerifier(), drift_ratio=None)
    closer.start(None)
    far = {**history.odometry_pose, 5: at_x(3.0)}.__getitem__  # the estimate: 3 m from 0
    (record,) = closer.verify(query, [LoopCandidate(0, 0.9, 0.0)], history, far)
    assert not record.accepted and record.reason.startswith("ambiguous")
    assert f"{3.0:.1f} m apart" in record.reason and 3.0 > AMBIGUOUS_M
    near = {**history.odometry_pose, 5: at_x(0.5)}.__getitem__
    (record,) = closer.verify(query, [LoopCandidate(0, 0.9, 0.0)], history, near)
    assert record.accepted
