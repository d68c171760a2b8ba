"""odometry.deskew=auto: deskew real scans with per-point stamps, never the simulator's."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from dlc.errors import ConfigError
from dlc.slam.baselines import kiss_settings
from dlc.slam.odometry import points_motion_compensated, resolve_deskew


@pytest.mark.parametrize(
    "meta, compensated",
    [
        ({}, False),  # real recordings (KITTI, a folder of scans): raw sensor frames
        ({"generator": "dlc.sim"}, True),  # simulator output written before the key existed
        ({"generator": "dlc.sim", "points_motion_compensated": True}, True),
        ({"points_motion_compensated": False}, False),
    ],
)
def test_auto_follows_the_sequence(meta, compensated):
    seq = SimpleNamespace(meta=meta)
    assert points_motion_compensated(seq) is compensated
    assert resolve_deskew("auto", seq) is (not compensated)
    assert resolve_deskew(True, seq) is True and resolve_deskew(False, seq) is False
    assert kiss_settings({"deskew": "auto", "voxel_size_m": 1.0}, seq)["deskew"] is (
        not compensated
    )


def test_bad_setting():
    with pytest.raises(ConfigError, match="odometry.deskew='sometimes'"):
        resolve_deskew("sometimes", SimpleNamespace(meta={}))
