"""Intensity augmentation (dlc.data.augment): each step by hand, then the random composition."""

import numpy as np
import pytest

from dlc.data.augment import (
    IntensityAugmentConfig,
    augment_intensity,
    constant_intensity,
    gamma_intensity,
    patch_intensity,
    scale_intensity,
)


def cloud() -> np.ndarray:
    """Five points along x (0..4 m) with intensities 0, 0.25, 0.5, 0.75, 1."""
    x = np.arange(5, dtype=np.float32)
    return np.c_[x, np.zeros(5), np.ones(5), np.linspace(0, 1, 5)].astype(np.float32)


def test_scale_gamma_constant_by_hand():
    pts = cloud()
    before = pts.copy()
    np.testing.assert_allclose(scale_intensity(pts, 2.0)[:, 3], [0, 0.5, 1, 1, 1])
    np.testing.assert_allclose(scale_intensity(pts, 0.5)[:, 3], [0, 0.125, 0.25, 0.375, 0.5])
    np.testing.assert_allclose(gamma_intensity(pts, 2.0)[:, 3], [0, 0.0625, 0.25, 0.5625, 1])
    np.testing.assert_allclose(gamma_intensity(pts, 0.5)[:, 3], np.sqrt(pts[:, 3]), rtol=1e-6)
    assert (constant_intensity(pts)[:, 3] == 0).all()
    assert (constant_intensity(pts, 0.3)[:, 3] == np.float32(0.3)).all()
    with pytest.raises(ValueError, match="gamma"):
        gamma_intensity(pts, 0.0)
    np.testing.assert_array_equal(pts, before)  # inputs are never modified
    assert scale_intensity(pts, 3.0)[:, :3].tolist() == pts[:, :3].tolist()


def test_patch_intensity_balls_multiply():
    pts = cloud()
    centres = np.array([[0.0, 0, 1], [1.5, 0, 1]])
    # ball 1 (r 1.1 m) holds x = 0, 1; ball 2 (r 0.6 m) holds x = 1, 2: x = 1 gets both gains
    out = patch_intensity(pts, centres, np.array([1.1, 0.6]), np.array([2.0, 0.5]))
    np.testing.assert_allclose(out[:, 3], [0, 0.25, 0.25, 0.75, 1.0])


def test_augment_intensity_steps_from_the_config():
    pts = cloud()
    rng = np.random.default_rng(0)
    off = IntensityAugmentConfig(enabled=True, prob=0.0)
    np.testing.assert_array_equal(augment_intensity(pts, rng, off), pts)
    disabled = IntensityAugmentConfig(prob=1.0, dropout_prob=1.0)  # enabled: false by default
    state = rng.bit_generator.state
    np.testing.assert_array_equal(augment_intensity(pts, rng, disabled), pts)
    assert rng.bit_generator.state == state  # nothing drawn: the caller's stream is untouched
    drop = IntensityAugmentConfig(enabled=True, prob=1.0, dropout_prob=1.0, dropout_zero_prob=1.0)
    assert (augment_intensity(pts, rng, drop)[:, 3] == 0).all()
    const = IntensityAugmentConfig(enabled=True, prob=1.0, dropout_prob=1.0, dropout_zero_prob=0.0)
    values = augment_intensity(pts, rng, const)[:, 3]
    assert len(set(values.tolist())) == 1 and 0 < values[0] < 1
    fixed = IntensityAugmentConfig(enabled=True, prob=1.0, gain=(2.0, 2.0), gamma=(2.0, 2.0),
                                   dropout_prob=0.0, patches=(0, 0))  # fmt: skip
    np.testing.assert_allclose(augment_intensity(pts, rng, fixed)[:, 3], [0, 0.25, 1, 1, 1])


def test_augment_intensity_random_but_reproducible():
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-10, 10, (2000, 3)), rng.uniform(0, 1, 2000)].astype(np.float32)
    cfg = IntensityAugmentConfig(enabled=True, prob=1.0, dropout_prob=0.0)
    a = augment_intensity(pts, np.random.default_rng(7), cfg)
    b = augment_intensity(pts, np.random.default_rng(7), cfg)
    c = augment_intensity(pts, np.random.default_rng(8), cfg)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[:, 3], c[:, 3])
    np.testing.assert_array_equal(a[:, :3], pts[:, :3])
    assert a[:, 3].min() >= 0 and a[:, 3].max() <= 1 and a.dtype == np.float32
    # the intensities change but keep their order within the view (gain and gamma are monotone)
    out = augment_intensity(pts, np.random.default_rng(3), IntensityAugmentConfig(
        enabled=True, prob=1.0, dropout_prob=0.0, patches=(0, 0)))  # fmt: skip
    inside = (out[:, 3] > 0) & (out[:, 3] < 1)
    order = np.argsort(pts[inside, 3])
    assert (np.diff(out[inside, 3][order]) >= 0).all()
    assert not np.allclose(out[:, 3], pts[:, 3])
    assert len(augment_intensity(pts[:0], np.random.default_rng(0), cfg)) == 0
