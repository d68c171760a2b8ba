"""The line-of-sight cue (dlc.geometry.visibility) by hand and as a property, and D-Net reading it:
patches carry the map's gaps, a few training steps lower the loss, forward demands them."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from test_denoise_data import write_tiny_sequence

from dlc.data.denoise_dataset import DenoisePatches, PatchConfig, synthetic_maps
from dlc.geometry.visibility import occlusion_gap
from dlc.losses.denoise import DenoiseLoss
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig, point_visibility

VIS = DenoiseNetConfig(k_small=4, k_large=6, widths=[8, 16], lstm_hidden=8, head=[8],
                       visibility_feature=True)  # fmt: skip


def test_gap_by_hand():
    pts = np.array([
        [10.0, 0.0, 0.0],    # a pane's echo
        [15.0, 0.05, 0.0],   # behind it, same ray: 1 - 10 / 15
        [20.0, 0.5, 0.0],    # 1.4 deg off: the next azimuth bin, still in the window
        [0.0, 8.0, 0.0],     # another direction, alone: 0
        [30.0, 0.0, 5.0],    # 9.5 deg up: another elevation bin, alone: 0
        [-12.0, -0.01, 0.0],  # -179.95 deg ...
        [-18.0, 0.01, 0.0],  # ... and +179.97 deg: neighbours across the wrap, 1 - 12 / 18
    ])  # fmt: skip
    got = occlusion_gap(pts, azimuth_step_deg=1.0, elevation_step_deg=0.5, azimuth_window=3)
    r = np.linalg.norm(pts, axis=1)
    want = [0.0, 1 - r[0] / r[1], 1 - r[0] / r[2], 0.0, 0.0, 0.0, 1 - r[5] / r[6]]
    np.testing.assert_allclose(got, want, atol=1e-6)
    # a one-bin window does not look into the neighbouring azimuth bin
    assert occlusion_gap(pts, 1.0, 0.5, azimuth_window=1)[2] == 0.0
    assert occlusion_gap(pts[:0]).shape == (0,)
    # a driver's (0, 0, 0) "no return" hides nothing and gets 0 itself
    zeros = np.r_[pts, np.zeros((2, 3))]
    np.testing.assert_allclose(occlusion_gap(zeros), [*want, 0.0, 0.0], atol=1e-6)
    with pytest.raises(ValueError, match="odd"):
        occlusion_gap(pts, azimuth_window=2)
    with pytest.raises(ValueError, match="positive"):
        occlusion_gap(pts, azimuth_step_deg=0.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.1, 10.0), quarter=st.integers(0, 3))
def test_gap_is_in_range_and_invariant_to_scale_and_quarter_turns(seed, scale, quarter):
    """Angular bins only: scaling about the sensor changes nothing, nor does a yaw by a whole
    number of bins (a quarter turn is 90 one-degree bins); the nearest point of each bin has 0."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-30, 30, (300, 3))
    pts = pts[np.linalg.norm(pts, axis=1) > 0.5]
    gap = occlusion_gap(pts)
    assert gap.dtype == np.float32 and np.all((gap >= 0) & (gap < 1))
    np.testing.assert_allclose(occlusion_gap(pts * scale), gap, atol=1e-5)
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][quarter]
    turned = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    # points within float round-off of a bin border may change bins under the turn
    az = np.degrees(np.arctan2(pts[:, 1], pts[:, 0])) % 1.0
    el = (np.degrees(np.arcsin(pts[:, 2] / np.linalg.norm(pts, axis=1))) + 90) % 0.5
    far = (np.minimum(az, 1 - az) > 1e-6) & (np.minimum(el, 0.5 - el) > 1e-6)
    if far.all():
        np.testing.assert_allclose(occlusion_gap(turned), gap, atol=1e-5)
    assert gap[np.argmin(np.linalg.norm(pts, axis=1))] == 0.0


def test_dnet_reads_the_gap_and_trains_with_it(tmp_path):
    root = tmp_path / "syn"
    write_tiny_sequence(root, "00", frames=6, seed=4)
    maps = synthetic_maps(root, ["00"], window=3, stride=2)
    ds = DenoisePatches(maps, VIS, PatchConfig(n_query=64, n_context=192, n_gt=96), 1,
                        tmp_path / "cache")  # fmt: skip
    sample = ds[0]
    lm = ds.cache.get(*ds.maps[0])[0]
    map_gaps = point_visibility(VIS, lm.points[:, :3])
    assert sample["visibility"].shape == (2, 192)  # views x context points
    assert set(np.round(sample["visibility"][0].numpy(), 6)) <= set(np.round(map_gaps, 6))
    from dlc.train.denoise_task import DenoiseTask

    torch.manual_seed(0)
    task = DenoiseTask(DenoiseNet(VIS), DenoiseLoss())
    batch = {k: v[None] for k, v in sample.items()}
    opt = torch.optim.Adam(task.parameters(), lr=3e-3)
    first = float(task.training_step(batch)["loss"].detach())
    for _ in range(30):
        terms = task.training_step(batch)
        opt.zero_grad()
        terms["loss"].backward()
        opt.step()
    assert float(task.training_step(batch)["loss"].detach()) < 0.8 * first
    # the gap changes the outlier logit, and the network refuses to run without it
    net = task.model.eval()
    pts = lm.points
    small, large, counts = net.sample_neighbors(pts[:, :3], 0)
    args = [torch.from_numpy(a) for a in (pts[:, :3], pts[:, 3], np.arange(len(pts)), small,
                                          large, counts)]  # fmt: skip
    with torch.no_grad():
        base = net(*args, torch.from_numpy(map_gaps))["logit"]
        moved = net(*args, torch.from_numpy(np.clip(map_gaps + 0.5, 0, 1)))["logit"]
    assert not torch.allclose(base, moved)
    with pytest.raises(ValueError, match="occlusion gaps"):
        net(*args)
    assert (
        DenoiseNet(VIS).flops_per_point()
        == DenoiseNet(
            DenoiseNetConfig(**{**VIS.__dict__, "visibility_feature": False})
        ).flops_per_point()
        + 2 * VIS.head[0]
    )
