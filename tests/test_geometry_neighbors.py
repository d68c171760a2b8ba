import numpy as np
import pytest

from dlc.errors import ConfigError
from dlc.geometry.neighbors import BACKENDS, build


@pytest.fixture
def cloud():
    return np.random.default_rng(0).uniform(-1, 1, size=(500, 3))


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_radius_and_knn_match_brute_force(cloud, backend):
    idx = build(cloud, backend)
    q = cloud[:20] + 0.01
    d_all = np.linalg.norm(q[:, None] - cloud[None], axis=2)
    for row, got in zip(d_all, idx.radius(q, 0.3), strict=True):
        assert set(got.tolist()) == set(np.flatnonzero(row <= 0.3).tolist())
    d, i = idx.knn(q, 5)
    np.testing.assert_allclose(d, np.sort(d_all, axis=1)[:, :5], atol=1e-12)
    np.testing.assert_allclose(np.take_along_axis(d_all, i, 1), d, atol=1e-12)


def test_sample_within_stays_inside_and_pads(cloud):
    idx = build(cloud)
    s = idx.sample_within(cloud, 0.2, 16, rng=1)
    assert s.shape == (500, 16) and s.dtype == np.int64
    dist = np.linalg.norm(cloud[s] - cloud[:, None], axis=2)
    assert (dist <= 0.2 + 1e-12).all()
    # a sparse point: only itself and one other within r -> repetition, never outside
    pts = np.array([[0, 0, 0], [0.05, 0, 0], [5, 0, 0]], float)
    s = build(pts).sample_within(pts, 0.1, 16, rng=0)
    assert set(s[0].tolist()) == {0, 1} and set(s[2].tolist()) == {2}
    # enough candidates -> no repetition
    dense = build(cloud).sample_within(cloud[:5], 1.5, 16, rng=0)
    assert all(len(set(r.tolist())) == 16 for r in dense)


def test_sample_is_seeded_and_random(cloud):
    idx = build(cloud)
    a = idx.sample_within(cloud, 0.4, 8, rng=3)
    b = idx.sample_within(cloud, 0.4, 8, rng=3)
    c = idx.sample_within(cloud, 0.4, 8, rng=4)
    np.testing.assert_array_equal(a, b)
    assert (a != c).any()


def test_two_radii_and_empty_ball(cloud):
    idx = build(cloud)
    small, large = idx.sample_two_radii(cloud[:50], (0.1, 0.5), (16, 16), rng=0)
    ds = np.linalg.norm(cloud[small] - cloud[:50, None], axis=2)
    dl = np.linalg.norm(cloud[large] - cloud[:50, None], axis=2)
    assert ds.max() <= 0.1 + 1e-12 and dl.max() <= 0.5 + 1e-12 and dl.max() > 0.1
    far = np.array([[10.0, 10.0, 10.0]])
    s = idx.sample_within(far, 0.1, 4, rng=0)  # nothing within r: the nearest point
    nearest = np.argmin(np.linalg.norm(cloud - far, axis=1))
    assert (s == nearest).all()


def test_bad_inputs():
    with pytest.raises(ConfigError, match="octree_nope"):
        build(np.zeros((3, 3)), "octree_nope")
    with pytest.raises(ValueError, match="empty"):
        build(np.zeros((0, 3))).sample_within(np.zeros((1, 3)), 0.1, 4)
    with pytest.raises(ValueError, match="shape"):
        build(np.zeros((5, 2)))
    idx = build(np.zeros((3, 3)))  # duplicates
    assert idx.sample_within(np.zeros((1, 3)), 0.1, 5, rng=0).shape == (1, 5)
    d, i = idx.knn(np.zeros((1, 3)), 10)  # k > N pads
    assert d.shape == (1, 10)


def test_dense_ball_is_sampled_uniformly_not_just_its_core():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, size=(40000, 3))  # ~5000 points inside a unit ball
    idx = build(pts)
    q = np.zeros((200, 3))
    s = idx.sample_within(q, 1.0, 16, rng=0, max_candidates=64)
    dist = np.linalg.norm(pts[s], axis=2)
    assert dist.max() <= 1.0
    # uniform in the ball: median radius 0.5^(1/3) ~ 0.79; the 64 nearest would be < 0.16
    assert np.median(dist) == pytest.approx(0.5 ** (1 / 3), abs=0.05)
    assert all(len(set(r.tolist())) == 16 for r in s)
