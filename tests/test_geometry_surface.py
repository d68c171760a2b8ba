import numpy as np
import pytest

from dlc.geometry.curvature import (
    curvature_weights,
    normal_section_curvature,
    surface_variation,
)
from dlc.geometry.normals import pca_normals
from dlc.geometry.voxel import voxel_downsample, voxel_downsample_indices

RNG = np.random.default_rng(0)


def sphere(r, n=6000):
    v = RNG.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return r * v, v


def cylinder(r, n=6000):
    th, z = RNG.uniform(0, 2 * np.pi, n), RNG.uniform(-2, 2, n)
    p = np.stack([r * np.cos(th), r * np.sin(th), z], 1)
    return p, np.stack([np.cos(th), np.sin(th), 0 * z], 1)


def test_plane_curvature_zero_and_normals_toward_sensor():
    xy = RNG.uniform(-5, 5, size=(3000, 2))
    pts = np.c_[xy, np.full(3000, -1.7)]
    n = pca_normals(pts, k=12)
    assert np.allclose(n, [0, 0, 1], atol=1e-5)  # sensor at origin, above the plane
    n_below = pca_normals(pts, k=12, sensor=np.array([0, 0, -10.0]))
    assert np.allclose(n_below, [0, 0, -1], atol=1e-5)
    assert np.abs(normal_section_curvature(pts, k=12)).max() < 1e-6
    assert surface_variation(pts).max() < 1e-8


@pytest.mark.parametrize("radius", [0.5, 2.0])
def test_sphere_mean_curvature(radius):
    p, n = sphere(radius)
    mean, k1, k2 = normal_section_curvature(p, n, k=16, return_principal=True)
    assert np.median(mean) == pytest.approx(1 / radius, rel=0.02)
    assert np.median(k1 - k2) < 0.05 / radius


def test_cylinder_mean_and_principal():
    p, n = cylinder(1.5)
    mean, k1, k2 = normal_section_curvature(p, n, k=16, return_principal=True)
    assert np.median(mean) == pytest.approx(1 / 3.0, rel=0.02)
    assert np.median(k1) == pytest.approx(1 / 1.5, rel=0.02)
    assert abs(np.median(k2)) < 0.02


def test_curvature_with_pca_normals_sphere_from_inside():
    p, _ = sphere(2.0)
    # sensor at the centre: normals point inward, surface bends toward them -> negative
    mean = normal_section_curvature(p, pca_normals(p, k=16), k=16)
    assert np.median(mean) == pytest.approx(-0.5, rel=0.05)


def test_degenerate_inputs():
    assert normal_section_curvature(np.zeros((2, 3))).shape == (2,)
    n = pca_normals(np.array([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]]))
    assert np.allclose(n, [[-1, 0, 0]] * 4)  # duplicates: fall back to the sensor direction
    assert pca_normals(np.zeros((0, 3))).shape == (0, 3)


def test_curvature_weights_range():
    w = curvature_weights(np.array([0.0, 0.1, 1.0, 10.0, -10.0]), floor=0.2, quantile=0.5)
    assert w.min() == pytest.approx(0.2) and w.max() == pytest.approx(1.0)
    assert w[0] == pytest.approx(0.2) and w[3] == w[4] == pytest.approx(1.0)


def test_voxel_downsample():
    pts = np.array([[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [1.5, 0, 0]])
    assert voxel_downsample(pts, 1.0).shape == (2, 3)
    idx = voxel_downsample_indices(pts, 1.0, rng=np.random.default_rng(0))
    assert len(idx) == 2 and 2 in idx
    with pytest.raises(ValueError):
        voxel_downsample(pts, 0.0)
