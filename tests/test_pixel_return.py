"""Range-image pixels: the closest return, or the supported one (a surface: several rays of the
pixel agree on it, or the next firing lies beside it) that a lone near return such as a
snowflake does not hide."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dlc.errors import ConfigError
from dlc.loop.lcnet import load_lcnet
from dlc.loop.preprocess import network_projection
from dlc.loop.range_image import RangeProjection
from dlc.models.lc_net import LCNetConfig

GRID = dict(rows=4, cols=36, fov_up_deg=10.0, fov_down_deg=-10.0, max_range=80.0)


def ray(azimuth_deg: float, elevation_deg: float, range_m: float) -> list[float]:
    """A return (x, y, z, intensity) at that azimuth / elevation (degrees) and range (metres);
    the intensity is the range, so the test can tell which return a pixel shows."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return [range_m * np.cos(el) * np.cos(az), range_m * np.cos(el) * np.sin(az),
            range_m * np.sin(el), range_m]  # fmt: skip


def shown(proj: RangeProjection, points: list[list[float]]) -> np.ndarray:
    return proj.project(np.array(points, np.float32))["range"]


def test_a_lone_near_return_does_not_hide_the_wall_behind_it():
    # one pixel (azimuth 0-10 deg, elevation 0-5 deg): four rays on a wall at 12 m, one flake at 3 m
    pixel = [ray(2 + 2 * k, 2.0, 12.0 + 0.05 * k) for k in range(4)] + [ray(5, 3.0, 3.0)]
    closest = shown(RangeProjection(**GRID), pixel)
    supported = shown(RangeProjection(**GRID, pixel_return="supported"), pixel)
    assert closest[closest > 0].tolist() == pytest.approx([3.0])
    assert supported[supported > 0].tolist() == pytest.approx([12.0])


def test_near_structure_that_rays_agree_on_is_kept_and_a_lone_ray_still_shows():
    proj = RangeProjection(**GRID, pixel_return="supported")
    pole = [ray(3, 2.0, 4.0), ray(5, 2.5, 4.1), ray(7, 2.0, 15.0)]  # a pole in front of a wall
    assert shown(proj, pole)[shown(proj, pole) > 0].tolist() == pytest.approx([4.0])
    alone = [ray(3, 2.0, 7.0)]  # a sparse sensor: one ray in the pixel, nothing to agree with
    assert shown(proj, alone)[shown(proj, alone) > 0].tolist() == pytest.approx([7.0])


def test_a_pole_seen_by_one_ray_per_pixel_is_kept_through_its_neighbour_firings():
    # a wall at 12 m fired every degree on two beams; a thin pole at 4 m hit by the firings at
    # 9 and 10 deg, which fall into two pixels (columns 0-10 and 10-20 deg); a flake at 3 m
    wall = [ray(az, el, 12.0) for az in range(60) for el in (2.0, -3.0)]
    pole = [ray(9.0, 2.0, 4.0), ray(10.0, 2.0, 4.0)]
    flake = [ray(25.0, 2.0, 3.0)]
    points = np.array(wall + pole + flake, np.float32)
    proj = RangeProjection(**GRID, pixel_return="supported")
    image = proj.project(points)["range"]
    rows, cols, _ = proj.pixel_coords(points[-3:])  # the pole's two pixels and the flake's
    assert len(set(cols.tolist())) == 3
    assert image[rows, cols].tolist() == pytest.approx([4.0, 4.0, 12.0])  # pole, pole, no flake
    # without the neighbour test only rays of the same pixel count: the wall hides the pole
    same_pixel = RangeProjection(**GRID, pixel_return="supported", support_spacing=0.0)
    assert same_pixel.project(points)["range"][rows, cols].tolist() == pytest.approx([12.0] * 3)
    with pytest.raises(ConfigError, match="support_spacing"):
        RangeProjection(**GRID, pixel_return="supported", support_spacing=-1.0)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 359), st.floats(-9, 9), st.floats(1.5, 70)),
                min_size=1, max_size=60))  # fmt: skip
def test_supported_pixels_hold_a_return_of_that_pixel_and_one_per_pixel_is_the_same(rays):
    points = np.array([ray(*r) for r in rays], np.float32)
    closest = RangeProjection(**GRID).project(points)
    supported = RangeProjection(**GRID, pixel_return="supported").project(points)
    # the same pixels are filled, each with a return of its own pixel, never nearer than closest
    assert np.array_equal(closest["index"] >= 0, supported["index"] >= 0)
    filled = supported["index"] >= 0
    assert np.all(supported["range"][filled] >= closest["range"][filled])
    np.testing.assert_allclose(
        supported["intensity"][filled], supported["range"][filled], rtol=1e-5
    )
    if filled.sum() == len(points):  # one return per pixel: nothing to choose between
        np.testing.assert_array_equal(closest["index"], supported["index"])


def test_the_rule_is_part_of_the_projection_record_only_when_not_closest():
    assert "pixel_return" not in RangeProjection(**GRID).to_dict()  # records made before it
    record = RangeProjection(**GRID, pixel_return="supported").to_dict()
    assert record["pixel_return"] == "supported"
    assert RangeProjection(**record) == RangeProjection(**GRID, pixel_return="supported")
    with pytest.raises(ConfigError, match="pixel_return='farthest'"):
        RangeProjection(**GRID, pixel_return="farthest")


def test_the_network_projection_takes_the_rule_from_the_model():
    sensor = {"rows": 64, "fov_up_deg": 2.0, "fov_down_deg": -24.8, "max_range": 120.0}
    assert network_projection(sensor, LCNetConfig()).pixel_return == "closest"
    proj = network_projection(sensor, LCNetConfig(pixel_return="supported"))
    assert proj.pixel_return == "supported" and proj.shape == (16, 180)


def test_the_shipped_checkpoints_record_their_pixel_rule_for_both_projections():
    root = Path(__file__).resolve().parents[1] / "checkpoints"
    for name, rule in (("lc_net.pt", "supported"), ("lc_net_narrow.pt", "closest")):
        model, train_projection, _ = load_lcnet(root / name)
        assert model.cfg.pixel_return == rule  # projection=sensor builds from the model config
        assert train_projection.pixel_return == rule  # projection=checkpoint
