"""odometry.max_range_m=auto: KISS-ICP's range from a recording's own ranges (sensor=auto, so
dataset=generic and dataset=rosbag by default), the same for the harness and the baselines;
inspect_data names the distribution, the range and keyframe-export clouds."""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from dlc.config_path import config_dir
from dlc.errors import ConfigError, DataError
from dlc.eval.inspect_data import inspect, keyframe_export_signs
from dlc.io import GenericFolderSequence
from dlc.io.kitti import write_scan, write_times
from dlc.slam.odometry_range import RangeProfile, range_profile, resolve_max_range
from dlc.slam.pipeline import build_baseline, build_pipeline


def _ring_scan(ranges_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Returns at exactly ``ranges_m`` in random directions, intensity 0.5."""
    d = rng.normal(size=(len(ranges_m), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.column_stack([d * ranges_m[:, None], np.full(len(ranges_m), 0.5)]).astype(np.float32)


def _folder(tmp_path, ranges_m, scans=6, times=None):
    rng = np.random.default_rng(0)
    folder = tmp_path / "scans"
    folder.mkdir(parents=True)
    for i in range(scans):
        write_scan(folder / f"{i:06d}.bin", _ring_scan(np.asarray(ranges_m, float), rng))
    if times is not None:
        write_times(tmp_path / "times.txt", np.asarray(times, float))
    return folder


def _composed(script: str, overrides: list[str]):
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        return compose(script, overrides=overrides)


@pytest.mark.parametrize(
    "ranges_m, want_m",
    [
        (np.repeat(np.arange(1.0, 11.0), 30), 25.0),  # p90 of 1..10 = 9.1; 2.5 x = 22.75 -> 25
        (np.full(300, 4.0), 20.0),  # 10 m: raised to the 20 m floor
        (np.full(300, 60.0), 100.0),  # 150 m: KISS-ICP's 100 m at most
    ],
)
def test_the_rule_by_hand(tmp_path, ranges_m, want_m):
    """2.5 x the 90th percentile of the ranges, rounded to 5 m, within 20-100 m."""
    profile = range_profile(GenericFolderSequence(_folder(tmp_path, ranges_m)))
    assert profile.percentiles[90.0] == pytest.approx(np.percentile(ranges_m, 90), rel=1e-5)
    assert profile.odometry_max_range_m == want_m
    assert profile.scans == 6 and profile.points == 6 * len(ranges_m)


def test_returns_at_the_sensor_are_not_the_scene(tmp_path):
    """Returns within 0.3 m (housing, invalid zeros) are left out of the distribution."""
    ranges = np.concatenate([np.zeros(200) + 0.1, np.repeat(np.arange(1.0, 11.0), 30)])
    profile = range_profile(GenericFolderSequence(_folder(tmp_path, ranges)))
    assert profile.points == 6 * 300 and profile.odometry_max_range_m == 25.0
    with pytest.raises(DataError, match="odometry.max_range_m"):
        range_profile(GenericFolderSequence(_folder(tmp_path / "b", np.full(50, 0.1))))


def test_a_folder_runs_kiss_icp_at_the_range_of_its_scans(tmp_path):
    """dataset=generic (sensor=auto): the harness and the baselines take the range (and
    1 % of it as map voxels) from the scans; a number or a named sensor wins."""
    folder = _folder(tmp_path, np.repeat(np.arange(1.0, 11.0), 30))
    seq = GenericFolderSequence(folder)
    own = ["dataset=generic", f"dataset.path={folder}"]
    cfg = _composed("run_slam", own)
    assert cfg.odometry.max_range_m == "auto"
    front_end = build_pipeline(cfg, seq, "generic").front_end
    assert front_end.config.data.max_range == 25.0
    assert front_end.config.mapping.voxel_size == pytest.approx(0.25)
    baseline = build_baseline(_composed("run_baseline", own), seq, "generic").front_end
    assert baseline.config.odometry.preprocessing.max_range == 25.0  # KISS-SLAM
    fixed = build_pipeline(_composed("run_slam", [*own, "odometry.max_range_m=70"]), seq)
    assert fixed.front_end.config.data.max_range == 70.0
    named = build_pipeline(_composed("run_slam", [*own, "sensor=vlp16"]), seq)
    assert named.front_end.config.data.max_range == 100.0  # the sensor config's (KISS-ICP's)


@pytest.mark.parametrize("bad", ["far", "-5", 0, float("nan")])
def test_a_bad_range_names_the_setting(bad):
    with pytest.raises(ConfigError, match="odometry.max_range_m"):
        resolve_max_range(bad, None)


def test_without_a_sequence_auto_is_kiss_icps_range():
    assert resolve_max_range("auto", None) == 100.0
    assert resolve_max_range("35", None) == 35.0


def test_inspect_data_names_the_ranges_and_the_range_they_imply(tmp_path):
    folder = _folder(tmp_path, np.repeat(np.arange(1.0, 11.0), 30), times=np.arange(6) * 0.1)
    cfg = _composed("inspect_data", ["dataset=generic", f"dataset.path={folder}",
                                     f"dataset.times={tmp_path / 'times.txt'}"])  # fmt: skip
    facts = inspect(cfg, "generic")["facts"]
    assert facts["ranges"].startswith("median 5.5 m, 90% within 9.1 m")
    assert facts["odometry_range"].startswith("auto: 25 m")
    named = _composed("inspect_data", ["dataset=generic", f"dataset.path={folder}", "sensor=vlp16"])
    assert inspect(named, "generic")["facts"]["odometry_range"].startswith(
        "100 m (set: odometry.max_range_m or the sensor config); the ranges imply 25 m"
    )


def test_keyframe_exports_are_told_from_raw_sweeps(tmp_path):
    """Irregular scan times without per-point times: another SLAM system's keyframe clouds."""
    exported = np.cumsum([0.0, 0.2, 0.7, 0.3, 0.2, 0.5, 0.2, 0.6])
    text = keyframe_export_signs(exported, stamped=0, times_given=True)
    assert text is not None and "keyframe clouds" in text and "0.20-0.67 s apart" in text
    assert keyframe_export_signs(np.arange(8) * 0.1, stamped=0, times_given=True) is None
    assert keyframe_export_signs(exported, stamped=3, times_given=True) is None  # raw sweeps
    assert keyframe_export_signs(exported, stamped=0, times_given=False) is None  # assumed
    folder = _folder(tmp_path, np.repeat(np.arange(1.0, 11.0), 30), scans=8, times=exported)
    cfg = _composed("inspect_data", ["dataset=generic", f"dataset.path={folder}",
                                     f"dataset.times={tmp_path / 'times.txt'}"])  # fmt: skip
    assert any("keyframe clouds" in w for w in inspect(cfg, "generic")["warnings"])


def test_describe_reads_as_the_table_prints_it():
    profile = RangeProfile({50.0: 10.7, 90.0: 24.0, 99.0: 42.6}, 20, 97971)
    assert profile.describe() == (
        "median 10.7 m, 90% within 24.0 m, 99% within 42.6 m (97971 returns of 20 scans)"
    )
    assert profile.odometry_max_range_m == 60.0
