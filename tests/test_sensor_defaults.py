"""Sensor-aware defaults: the KITTI HDL-64E scan correction only for KITTI's
HDL-64E, odometry range / voxel from the sensor config where KISS-ICP's are wrong, and the
intensity scale of the sensor group handed to the readers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from dlc.config_path import config_dir
from dlc.io import KittiSequence
from dlc.io.kitti import write_scan, write_times
from dlc.slam.odometry import resolve_scan_correction
from dlc.slam.pipeline import build_baseline, build_pipeline

SIMULATED = {"generator": "dlc.sim", "sensor": "hdl64"}


def composed(script: str, overrides: list[str] | None = None):
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        return compose(script, overrides=overrides or [])


@pytest.mark.parametrize(
    "dataset, sensor, meta, want",
    [
        ("kitti", "hdl64", {}, "kitti_hdl64"),  # KITTI's own recordings
        ("kitti", "hdl64", {"intensity_scale": 1.0}, "kitti_hdl64"),  # the reader's own record
        ("kitti", "hdl64", {"points_motion_compensated": True}, "kitti_hdl64"),  # a user's yaml
        ("kitti", "hdl64", SIMULATED, "none"),  # simulated HDL-64: no calibration defect
        ("kitti", "livox_avia", {}, "none"),  # another sensor in KITTI layout
        ("kitti", "vlp16", {}, "none"),
        ("kitti", "auto", {}, "none"),  # not known to be KITTI's HDL-64E
        ("kitti", None, {}, "none"),  # no sensor group
        ("generic", "hdl64", {}, "none"),
        ("synthetic", "hdl64", SIMULATED, "none"),
    ],
)
def test_auto_scan_correction_only_for_kittis_hdl64(dataset, sensor, meta, want):
    seq = SimpleNamespace(meta=meta)
    assert resolve_scan_correction("auto", dataset, seq, sensor) == want
    assert resolve_scan_correction("kitti_hdl64", dataset, seq, sensor) == "kitti_hdl64"
    assert resolve_scan_correction("none", dataset, seq, sensor) == "none"


@pytest.fixture
def kitti_layout(tmp_path):
    """Two tiny scans in KITTI layout, no meta.yaml (a real recording)."""
    seq = tmp_path / "sequences" / "00"
    rng = np.random.default_rng(0)
    for i in range(2):
        pts = np.c_[rng.uniform(-20, 20, (200, 3)), rng.uniform(0, 1, 200)]
        write_scan(seq / "velodyne" / f"{i:06d}.bin", pts.astype(np.float32))
    write_times(seq / "times.txt", [0.0, 0.1])
    return tmp_path


@pytest.mark.parametrize(
    "script, sensor, want",
    [
        ("run_slam", "hdl64", "kitti_hdl64"),
        ("run_slam", "livox_avia", "none"),
        ("run_baseline", "hdl64", "kitti_hdl64"),
        ("run_baseline", "livox_avia", "none"),  # the baselines see the same points
    ],
)
def test_pipelines_pass_the_sensor_group(kitti_layout, script, sensor, want):
    cfg = composed(script, [f"dataset.root={kitti_layout}", f"sensor={sensor}"])
    seq = KittiSequence(kitti_layout, "00")
    build = build_pipeline if script == "run_slam" else build_baseline
    assert build(cfg, seq, "kitti").scan_correction == want


@pytest.mark.parametrize(
    "sensor, range_m, voxel_m",
    [
        ("hdl64", 100.0, 1.0),
        ("vlp16", 100.0, 1.0),
        ("ouster64", 100.0, 1.0),
        ("vlp32c", 100.0, 1.0),
        ("livox_avia", 60.0, 0.6),
    ],  # fmt: skip
)
def test_odometry_range_and_voxel_per_sensor(sensor, range_m, voxel_m):
    """KISS-ICP's 100 m (1 m voxels) except where the sensor config sets its own (Livox Avia:
    60 m, 0.6 m voxels), the same for the harness and the baselines; an explicit
    odometry.max_range_m wins over the sensor's."""
    for script in ("run_slam", "run_baseline", "bench_odometry"):
        assert composed(script, [f"sensor={sensor}"]).odometry.max_range_m == range_m
    odometry = build_pipeline(composed("run_slam", [f"sensor={sensor}"]), None).front_end
    assert odometry.config.data.max_range == range_m
    assert odometry.config.mapping.voxel_size == pytest.approx(voxel_m)
    mine = composed("run_slam", [f"sensor={sensor}", "odometry.max_range_m=80"])
    assert mine.odometry.max_range_m == 80.0


@pytest.mark.parametrize("dataset", ["generic", "rosbag"])
@pytest.mark.parametrize(
    "script",
    ["run_slam", "run_baseline", "bench_odometry", "inspect_data", "eval_loop_closure",
     "eval_denoise", "bench_denoise"],
)  # fmt: skip
def test_own_recordings_default_to_the_sensor_inferred_from_them(script, dataset):
    """A folder of scans or a bag is a user's own sensor: sensor=auto unless sensor= names one;
    KITTI keeps its HDL-64E."""
    own = [f"dataset={dataset}", "dataset.path=x"]
    assert composed(script, own).sensor.name == "auto"
    assert composed(script, [*own, "sensor=vlp16"]).sensor.name == "vlp16"
    assert composed(script, [*own, "sensor=hdl64"]).sensor.name == "hdl64"
    if script in ("run_slam", "run_baseline", "bench_odometry", "inspect_data"):
        assert composed(script, ["dataset=kitti"]).sensor.name == "hdl64"


def test_a_simulated_sequence_runs_with_the_sensor_it_records(kitti_layout):
    """A simulator sequence's meta.yaml sensor sets the odometry as it sets the loop closer's
    (Livox Avia: 60 m), whatever the sensor group says; a recording without one keeps it."""
    import yaml

    meta = {**SIMULATED, "sensor": "livox_avia",
            "sensor_config": {"name": "livox_avia", "rows": 6, "fov_up_deg": 38.6,
                              "fov_down_deg": -38.6, "columns": 4000}}  # fmt: skip
    (kitti_layout / "sequences" / "00" / "meta.yaml").write_text(yaml.safe_dump(meta))
    seq = KittiSequence(kitti_layout, "00")
    cfg = composed("run_slam", [f"dataset.root={kitti_layout}"])  # sensor=hdl64 by default
    assert cfg.odometry.max_range_m == 100.0
    pipeline = build_pipeline(cfg, seq, "kitti")
    assert pipeline.front_end.config.data.max_range == 60.0
    assert pipeline.scan_correction == "none"
    baseline = build_baseline(composed("run_baseline", [f"dataset.root={kitti_layout}"]), seq)
    assert baseline.front_end.config.odometry.preprocessing.max_range == 60.0  # KISS-SLAM
    (kitti_layout / "sequences" / "00" / "meta.yaml").unlink()
    plain = build_pipeline(composed("run_slam", [f"dataset.root={kitti_layout}"]),
                           KittiSequence(kitti_layout, "00"), "kitti")  # fmt: skip
    assert plain.front_end.config.data.max_range == 100.0


def intensity_setting(script: str, overrides: list[str]):
    node = composed(script, overrides).dataset
    return OmegaConf.to_container(node, resolve=True)["intensity_scale"]


@pytest.mark.parametrize(
    "script, overrides, want",
    [
        ("run_slam", [], "auto"),
        ("run_slam", ["sensor=ouster64", "sensor.intensity_scale=65535"], 65535),
        ("run_slam", ["dataset=generic", "dataset.path=x", "sensor.intensity_scale=255"], 255),
        ("run_slam", ["dataset=rosbag", "dataset.path=x", "sensor.intensity_scale=255"], 255),
        ("run_slam", ["sensor=auto"], "auto"),
        ("run_slam", ["dataset.intensity_scale=raw"], "raw"),  # the dataset's own setting wins
        ("run_slam", ["dataset=synthetic", "sensor.intensity_scale=255"], 1),  # simulator: 0-1
        ("run_baseline", ["sensor=livox_avia", "sensor.intensity_scale=255"], 255),
        ("eval_denoise", ["dataset=kitti"], "auto"),  # no sensor group: auto
        ("calibrate_verification", ["dataset=kitti"], "auto"),
    ],
)
def test_dataset_intensity_scale_follows_the_sensor_group(script, overrides, want):
    assert intensity_setting(script, overrides) == want
