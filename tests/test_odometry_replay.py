"""odometry.replay: a run that replays the saved odometry of a sequence gives the registered
run's poses and keyframe local maps, reports no ms/frame, and refuses a record of other scans."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from kiss_icp.kiss_icp import KissICP
from slam_fixtures import tiny_synthetic

from dlc.errors import ConfigError, DataError
from dlc.io import KittiSequence
from dlc.keyframes import KeyframeBuilder
from dlc.slam.odometry import KissOdometry
from dlc.slam.odometry_replay import OdometryRecord, replay_mode
from dlc.slam.run_loop import Pipeline


@pytest.fixture(scope="module")
def sequence(tmp_path_factory) -> KittiSequence:
    return KittiSequence(tiny_synthetic(tmp_path_factory.getbasetemp()), "00")


def drive(sequence, out: Path, cache: Path, replay, **settings):
    """One run with keyframe local maps; (result, front end, keyframes)."""
    odometry = KissOdometry(max_num_threads=1, replay=replay, replay_cache=cache, **settings)
    pipe = Pipeline(odometry, KeyframeBuilder(local_map=True))
    out.mkdir()
    loop = pipe.start(sequence, out, progress=False)
    result = loop.drive()
    return result, odometry, loop.state.keyframes


def _no_registration(*args, **kwargs):
    raise AssertionError("KISS-ICP registered a frame of a replayed run")


@pytest.mark.parametrize("deskew", [False, True])
def test_a_replayed_run_is_the_registered_run(sequence, tmp_path, deskew):
    cache = tmp_path / "cache"
    first, odo_a, kfs_a = drive(sequence, tmp_path / "a", cache, "record", deskew=deskew)
    assert len(list(cache.glob("*.npz"))) == 1
    assert first.summary["odometry_replayed"] is False
    assert first.summary["ms_per_frame_median"] is not None

    with pytest.MonkeyPatch.context() as patch:  # a replayed run registers nothing
        patch.setattr(KissICP, "register_frame", _no_registration)
        again, odo_b, kfs_b = drive(sequence, tmp_path / "b", cache, True, deskew=deskew)
    assert again.summary["odometry_replayed"] is True
    assert again.summary["ms_per_frame_median"] is None  # the odometry was not timed
    np.testing.assert_array_equal(again.poses, first.poses)
    assert [k.frame_index for k in kfs_b] == [k.frame_index for k in kfs_a]
    for a, b in zip(kfs_a, kfs_b, strict=True):  # the same local maps, point for point
        np.testing.assert_array_equal(b.local_map, a.local_map)
    np.testing.assert_array_equal(odo_b.kiss.last_delta, odo_a.kiss.last_delta)


def test_other_settings_register_again_and_replay_false_leaves_no_record(sequence, tmp_path):
    cache = tmp_path / "cache"
    drive(sequence, tmp_path / "a", cache, "record", deskew=False)
    other, _, _ = drive(sequence, tmp_path / "b", cache, True, deskew=False, voxel_size_m=0.7)
    assert other.summary["odometry_replayed"] is False  # another key: registered and saved
    assert len(list(cache.glob("*.npz"))) == 2
    drive(sequence, tmp_path / "c", tmp_path / "unused", False, deskew=False)
    assert not (tmp_path / "unused").exists()


def test_a_record_of_other_points_stops_the_run(sequence, tmp_path):
    cache = tmp_path / "cache"
    drive(sequence, tmp_path / "a", cache, "record", deskew=False)
    (path,) = cache.glob("*.npz")
    record = OdometryRecord.load(path, len(sequence))
    record.fingerprints[3, 1] += 1.0  # as if frame 3 had been another scan
    record.save(path)
    with pytest.raises(DataError, match="frame 3 was recorded from other points"):
        drive(sequence, tmp_path / "b", cache, True, deskew=False)


@pytest.mark.parametrize(
    ("setting", "mode"),
    [
        (False, False),
        (None, False),
        ("false", False),
        ("true", True),
        (True, True),
        ("record", "record"),
    ],  # fmt: skip
)
def test_replay_setting(setting, mode):
    assert replay_mode(setting) == mode


def test_a_bad_replay_setting_names_the_choices():
    with pytest.raises(ConfigError, match="odometry.replay='always': use false, record or true"):
        KissOdometry(replay="always")
