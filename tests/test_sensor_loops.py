"""Loop acceptance per sensor (the checks of scripts/bench_sensors.py): the verifier's distance
gate and per-sensor thresholds, per-sensor settings completed from configs/sensor, the threshold
calibration with sensor=, and LC-Net's pooled sources projected per sequence sensor."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_verification import structured_scene

from dlc.errors import ConfigError
from dlc.geometry.se3 import inverse, make_pose, rotz, transform_points
from dlc.io.kitti import write_calib, write_poses, write_scan, write_times
from dlc.loop.range_image import sequence_sensor
from dlc.sim.config import suite_for_root
from dlc.slam.outputs import LOOP_COLUMNS
from dlc.slam.verification import LoopVerifier
from dlc.train.loopnet_task import LoopData

ROOT = Path(__file__).resolve().parents[1]


# -- verification -------------------------------------------------------------------------
@pytest.mark.parametrize("offset_m, accepted", [(2.0, True), (5.0, False)])
def test_a_loop_farther_than_the_loop_radius_is_rejected_however_well_it_registers(
    offset_m, accepted
):
    world = structured_scene(0)
    candidate_T_query = make_pose(rotz(0.3), [offset_m, 0.0, 0.0])
    query = transform_points(inverse(candidate_T_query), world)
    result = LoopVerifier().verify(query, world, initial_guess=candidate_T_query)
    assert result.fitness > 0.9  # the registration itself is right either way
    np.testing.assert_allclose(result.candidate_T_query[:3, 3], [offset_m, 0, 0], atol=0.05)
    assert result.accepted is accepted
    if not accepted:
        assert "5.0 m apart, more than 3.8 m" in result.reason
    # max_translation_m=None: no distance gate
    assert (
        LoopVerifier(max_translation_m=None)
        .verify(query, world, initial_guess=candidate_T_query)
        .accepted
    )


def test_sensor_thresholds_replace_the_groups_for_its_method_only():
    base = LoopVerifier(method="open3d")
    sensor = {"name": "x", "verification": {"open3d": {"min_fitness": 0.8},
                                            "kiss": {"min_fitness": 0.5}}}  # fmt: skip
    assert base.for_sensor(sensor).min_fitness == 0.8
    assert base.for_sensor(sensor).min_structure_fitness == base.min_structure_fitness
    assert LoopVerifier(method="kiss").for_sensor(sensor).min_fitness == 0.5
    assert base.for_sensor({"name": "hdl64"}) is base
    assert LoopVerifier(sensor_thresholds=False).for_sensor(sensor).min_fitness == 0.7
    with pytest.raises(ConfigError, match="voxel_size_m"):
        base.for_sensor({"name": "x", "verification": {"open3d": {"voxel_size_m": 1.0}}})


# -- per-sensor settings ------------------------------------------------------------------
class _Seq:
    def __init__(self, meta):
        self.meta = meta


def test_a_recorded_sensor_takes_its_configs_pipeline_settings():
    livox = yaml.safe_load((ROOT / "configs" / "sensor" / "livox_avia.yaml").read_text())
    s = sequence_sensor(_Seq({"sensor_config": {"name": "livox_avia", "rows": 6}}), {})
    assert s["rows"] == 6 and s["odometry"] == livox["odometry"]
    # what meta.yaml records wins; unknown names and data without meta.yaml are left alone
    s = sequence_sensor(
        _Seq({"sensor_config": {"name": "livox_avia", "rows": 6, "odometry": {"x": 1}}}), {}
    )
    assert s["odometry"] == {"x": 1}
    assert "odometry" not in sequence_sensor(_Seq({"sensor_config": {"name": "?", "rows": 6}}), {})
    assert sequence_sensor(_Seq(None), {"name": "hdl64"}) == {"name": "hdl64"}


# -- calibration --------------------------------------------------------------------------
def _calibration_run(root: Path, run: Path, sensor: str) -> None:
    """A sequence of 40 keyframes 2 m apart and a run folder whose loops.csv holds true loops
    (fitness 0.8-0.9), false ones (0.4-0.6, one at 0.75 / 0.7) and correct registrations 6 m
    apart (0.95, which only the distance gate rejects)."""
    poses = np.stack([make_pose(np.eye(3), [2.0 * (i % 20), 0.0, 0.0]) for i in range(40)])
    seq = root / "sequences" / "35"
    write_calib(seq / "calib.txt", np.eye(4))
    write_times(seq / "times.txt", np.arange(40) * 2.0)
    write_poses(root / "poses" / "35.txt", poses, np.eye(4))
    (seq / "meta.yaml").write_text(yaml.safe_dump({"sensor_config": {"name": sensor, "rows": 16}}))
    for i in range(40):
        write_scan(seq / "velodyne" / f"{i:06d}.bin", np.ones((4, 4), np.float32))
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"sequence": "35"}))
    rows = []
    for q in range(20, 40):
        kind = q % 4
        cand, fit, struct, t = {
            0: (q - 20, 0.85, 0.9, 0.5), 1: (q - 17, 0.95, 0.97, 6.0),
            2: (q - 30, 0.5, 0.6, 1.0), 3: (q - 20, 0.88, 0.92, 0.3),
        }[kind]  # fmt: skip
        if q == 22:
            fit, struct = 0.75, 0.7  # a false candidate above the fitness default
            cand = q - 12
        rows.append(dict(query=q, candidate=cand, query_frame=q, candidate_frame=cand,
                         score=0.9, yaw_deg=0.0, accepted=0, fitness=fit,
                         structure_fitness=struct, rmse_m=0.2, distinctiveness=0.5, tx_m=t,
                         ty_m=0.0, tz_m=0.0,
                         gt_distance_m="", reason=""))  # fmt: skip
    with open(run / "loops.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=LOOP_COLUMNS)
        w.writeheader()
        w.writerows(rows)


def _calibrate(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "scripts" / "calibrate_verification.py"), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_calibration_per_sensor_leaves_out_what_the_distance_gate_rejects(tmp_path):
    _calibration_run(tmp_path / "data", tmp_path / "run", "vlp16")
    data = f"dataset.root={tmp_path / 'data'}"
    res = _calibrate("sensor=vlp16", f"runs=[{tmp_path / 'run'}]", data,
                     f"out_dir={tmp_path / 'out'}")  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    got = json.loads((tmp_path / "out" / "calibration.json").read_text())
    # 10 true (kinds 0 and 3), 5 false far ones kept (kind 2 and q=22), 5 gated (kind 1)
    assert (got["true_total"], got["sensor"], got["method"]) == (10, "vlp16", "open3d")
    assert got["false_accepted"] == 0 and got["true_accepted"] == 10
    assert got["min_structure_fitness"] > 0.7 or got["min_fitness"] > 0.75
    assert got["configured"] == {"min_fitness": 0.7, "min_structure_fitness": 0.8,
                                 "true_accepted": 10, "false_accepted": 0}  # fmt: skip
    assert got["tightens_configured"] and "configs/sensor/vlp16.yaml" in res.stdout
    # runs of another sensor are refused, naming both
    res = _calibrate("sensor=ouster64", f"runs=[{tmp_path / 'run'}]", data,
                     f"out_dir={tmp_path / 'out2'}")  # fmt: skip
    assert res.returncode != 0 and "ouster64" in res.stderr and "vlp16" in res.stderr


# -- LC-Net data --------------------------------------------------------------------------
def _loop_data(root: Path, **kw) -> LoopData:
    base = dict(root=str(root / "a"), train_sequences=["10"], val_sequences=["19"],
                forbidden_sequences=["00", "50"], cache_dir=None, min_distance=2.0,
                search_radius=15.0, pairs_per_query=10, near_radius=6.0, far_per_query=4,
                revisit_gap_s=30.0, max_keyframes=None, gt_rows=None, gt_cols=None,
                pos_threshold=0.3, pos_max_distance=4.0, neg_threshold=0.15,
                neg_min_distance=8.0, pos_fraction=0.5, hard_fraction=0.25, epoch_size=8,
                val_size=8)  # fmt: skip
    return LoopData(**{**base, **kw})


def test_loop_data_pools_sources_and_refuses_test_sequences_in_any(tmp_path):
    for r in ("a", "b"):
        (tmp_path / r / "sequences").mkdir(parents=True)
    extra = [{"root": str(tmp_path / "b"), "train_sequences": [20, 21], "val_sequences": [35]}]
    data = _loop_data(tmp_path, extra_sources=extra)
    assert data.sources() == [(str(tmp_path / "a"), ["10"], ["19"]),
                              (str(tmp_path / "b"), ["20", "21"], ["35"])]  # fmt: skip
    bad = [{"root": str(tmp_path / "b"), "train_sequences": ["50"]}]
    with pytest.raises(ConfigError, match="50"):
        _loop_data(tmp_path, extra_sources=bad).sources()
    from dlc.errors import DataError

    with pytest.raises(DataError, match="sequences/"):
        _loop_data(tmp_path, extra_sources=[{"root": str(tmp_path / "c")}]).sources()


def test_sensor_checks_pass_and_fail_by_the_targets():
    from omegaconf import OmegaConf

    from dlc.eval.sensor_checks import checks, results_table

    targets = OmegaConf.create({"min_f1max": 0.6, "min_f1_ratio": 0.8, "max_loop_distance_m": 4})
    per = {
        "50": {"sensor": "vlp16", "lcnet": {"f1_max": 0.7, "f1": 0.6, "val_sequence": "s/35"},
               "scancontext": {"f1_max": 0.5, "f1": 0.4},
               "slam": {"accepted": 3, "max_distance_m": 2.1, "farther": 0}},
        "52": {"sensor": "livox_avia", "lcnet": {"f1_max": 0.5, "f1": 0.3},
               "scancontext": {"f1_max": 0.55}, "slam": {"accepted": 2, "max_distance_m": 6.0,
                                                        "farther": 1}},
    }  # fmt: skip
    got = {(c["sequence"], c["check"].split(" ")[0] + c["check"][-8:]): c["passed"]
           for c in checks(per, targets)}  # fmt: skip
    assert list(got.values()) == [True, True, True, True, False, False, False, False]
    ratio = [c for c in checks(per, targets) if "operating" in c["check"]]
    assert [round(c["value"], 3) for c in ratio] == [round(0.6 / 0.7, 3), 0.6]
    table = results_table(per)
    assert "| 50 | vlp16 | s/35 | 0.700 |" in table and "| 6.00 |" in table


def test_bench_sensors_names_the_suite_to_generate_when_its_sequences_are_missing(
    tmp_path, monkeypatch
):
    cmd = [sys.executable, str(ROOT / "scripts" / "bench_sensors.py"), f"root={tmp_path}",
           f"out_dir={tmp_path / 'out'}"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode == 2
    assert "no configs/suite option writes there" in res.stderr
    assert "['50', '51', '52']" in res.stderr
    # the suite that writes the default root (and the second test set's) is named; suite roots
    # are relative to the working directory
    monkeypatch.chdir(ROOT)
    assert suite_for_root("datasets/synthetic_sensors_test") == "sensors_test"
    assert suite_for_root("datasets/synthetic_sensors_check") == "sensors_check"
