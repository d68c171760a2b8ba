"""inspect_data: the facts against values read independently from the files, and the warnings
on suspicious input (names that sort differently as text and numbers, zero and repeated scans)."""

from __future__ import annotations

import numpy as np
from hydra import compose, initialize_config_dir
from slam_fixtures import copy_sequence, tiny_synthetic, write_points

from dlc.config_path import config_dir
from dlc.eval.inspect_data import inspect
from dlc.io.kitti import read_scan, read_times


def _cfg(root, *overrides):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("inspect_data", ["dataset=synthetic", f"dataset.root={root}", "frames=8",
                                        *overrides])  # fmt: skip


def test_facts_match_the_files(tmp_path):
    root = tiny_synthetic(tmp_path)
    seq = root / "sequences" / "00"
    scans = [read_scan(p) for p in sorted((seq / "velodyne").glob("*.bin"))[:8]]
    times = read_times(seq / "times.txt")
    out = inspect(_cfg(root), "synthetic")
    facts = out["facts"]
    counts = [len(s) for s in scans]
    assert facts["points_per_scan"] == (min(counts), int(np.median(counts)), max(counts))
    values = np.concatenate([s[:, 3] for s in scans])
    assert facts["intensity_range"] == (
        round(float(values.min()), 4),
        round(float(values.max()), 4),
    )
    assert facts["scan_rate_hz"] == round(1.0 / float(np.median(np.diff(times))), 2)
    assert facts["scan_correction"] == "none"  # simulated scans never get KITTI's fix
    assert (facts["sensor"], facts["beams"]) == ("vlp16 (meta.yaml)", 16)  # the simulated one
    # the VLP-16 keeps the default verification thresholds
    assert facts["loop_verification"] == "fitness >= 0.7, structure >= 0.8, at most 3.8 m apart"
    # a spinning sensor needs no trailing context for its loop descriptions (its config says
    # 360 deg; the simulator's meta.yaml does not record it)
    assert facts["loop_context"] == (
        "none, each keyframe alone: horizontal field of view 360 deg (sensor config)"
    )
    assert out["warnings"] == []


def test_suspicious_input_is_warned_about(tmp_path):
    data = copy_sequence(tiny_synthetic(tmp_path), tmp_path / "data")
    write_points(data, 2, np.zeros((300, 4), np.float32))
    seq = data / "sequences" / "00"
    for folder, suffix in (("velodyne", "bin"), ("labels", "label"), ("timestamps", "bin")):
        (seq / folder / f"000004.{suffix}").write_bytes(
            (seq / folder / f"000003.{suffix}").read_bytes()
        )  # frame 4 repeats frame 3
    for folder in ("velodyne", "labels", "timestamps"):
        for f in sorted((seq / folder).glob("*")):
            f.rename(f.with_name(f"{int(f.stem)}{f.suffix}"))  # 0.bin .. 23.bin
    out = inspect(_cfg(data, "frames=12"), "synthetic")
    text = " | ".join(out["warnings"])
    assert "scan names are not zero-padded" in text  # the reader's own check
    assert "all zeros" in text and "frames 2" in text
    assert "repeat the scan before them" in text and "frames 4" in text


def test_a_folder_of_scans_gets_the_sensor_inferred_from_them(tmp_path):
    """dataset=generic without sensor=: the beams and field of view come from the scans (the
    simulated VLP-16's +-15 deg), not from the HDL-64 default that KITTI runs keep; without a
    times file the scan rate is flagged as assumed."""
    seq = tiny_synthetic(tmp_path) / "sequences" / "00"
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("inspect_data", ["dataset=generic", f"dataset.path={seq / 'velodyne'}",
                                       "frames=8"])  # fmt: skip
    out = inspect(cfg, "generic")
    facts = out["facts"]
    assert facts["sensor"] == "auto (inferred)"
    # no times.txt: the rate is an assumption, and said to be one
    assert facts["scan_rate_hz"] == "10.0 (assumed: dataset.scan_period_s)"
    assert any("no scan times given" in w for w in out["warnings"])
    low, high = facts["fov_deg"]
    assert -18.0 < low < -14.0 and 14.0 < high < 17.0  # the VLP-16's +-15 deg (HDL-64: -24.8, 2)
    assert facts["loop_context"].endswith("360 deg (measured on the first scan)")
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        timed = compose("inspect_data", ["dataset=generic", f"dataset.path={seq / 'velodyne'}",
                                         f"dataset.times={seq / 'times.txt'}",
                                         "frames=8"])  # fmt: skip
    out = inspect(timed, "generic")
    assert out["facts"]["scan_rate_hz"] == round(
        1.0 / np.median(np.diff(read_times(seq / "times.txt"))), 2
    )
    assert not any("no scan times given" in w for w in out["warnings"])


def test_labelled_noise_cues_are_ratios_to_the_real_points():
    """Real points on a 1 m grid at 5 m, intensity 0.5; ghosts on a 4 m grid at 20 m,
    intensity 0.05: intensity x0.1, range x4, 8-NN distance x4, by construction."""
    from dlc.eval.inspect_data import labelled_noise
    from dlc.io.labels import CLEAN, GHOST

    def plane(x: float, step: float, intensity: float) -> np.ndarray:
        g = np.arange(-10, 11) * step
        yy, zz = np.meshgrid(g, g)
        pts = np.stack([np.full(yy.size, x), yy.ravel(), zz.ravel()], axis=1)
        return np.concatenate([pts, np.full((len(pts), 1), intensity)], axis=1)

    real, ghost = plane(5.0, 1.0, 0.5), plane(20.0, 4.0, 0.05)
    points = np.concatenate([real, ghost]).astype(np.float32)
    labels = np.concatenate([np.full(len(real), CLEAN), np.full(len(ghost), GHOST)])
    text = labelled_noise([(points, labels.astype(np.uint32))])
    assert text.startswith("ghost 50.0 % (x real: intensity 0.10, range 4.00, 8-NN distance 4.0")
    assert labelled_noise([]) is None
    assert labelled_noise([(real.astype(np.float32), np.zeros(len(real), np.uint32))]) == (
        "none (every labelled point is real)"
    )
