"""D-Net model, D-Net denoiser wrapper, classical filters and their bad-input behaviour."""

import math

import numpy as np
import pytest
import torch

from dlc.checkpoint import atomic_save
from dlc.denoise import DROR, ROR, SOR, NoDenoiser
from dlc.denoise.dnet import DNetDenoiser
from dlc.errors import ConfigError, DataError
from dlc.models import DenoiseNet, DenoiseNetConfig

SMALL = dict(widths=[8, 16, 32], lstm_hidden=16, head=[16])


def street(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    g = np.c_[rng.uniform(-8, 8, n), rng.uniform(-4, 4, n), np.full(n, -1.7)]
    w = np.c_[rng.uniform(-8, 8, n // 2), np.full(n // 2, 4.0), rng.uniform(-1.7, 2, n // 2)]
    out = np.r_[g, w]
    return np.c_[out, rng.uniform(0, 1, len(out))].astype(np.float32)


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return DenoiseNet(SMALL).eval()


def test_forward_shapes_and_bounds(model):
    pts = street(500)
    out = model.predict(pts)
    assert out["points"].shape == (len(pts), 3) and out["logit"].shape == (len(pts),)
    assert np.abs(out["disp"]).max() <= model.cfg.max_disp + 1e-6
    np.testing.assert_allclose(np.linalg.norm(out["normal"], axis=1), 1, atol=1e-4)
    np.testing.assert_allclose(out["points"], pts[:, :3] + out["disp"], atol=1e-5)


def test_chunking_does_not_change_results(model):
    pts = street(700)
    nb = model.sample_neighbors(pts[:, :3], 0)
    a = model.predict(pts, chunk=97, neighbors=nb)
    b = model.predict(pts, chunk=100000, neighbors=nb)
    np.testing.assert_allclose(a["logit"], b["logit"], atol=1e-4)
    c = model.predict(pts, chunk=97)  # same seed -> same neighbours -> same output
    np.testing.assert_allclose(a["logit"], c["logit"], atol=1e-4)


def test_fused_first_layer_equals_plain_mlp(model):
    """W1 q - W1 p (per-point projection) equals the MLP applied to relative coordinates."""
    enc = model.enc_small
    pts = torch.from_numpy(street(200)[:, :3])
    inten = torch.rand(len(pts))
    xyz_r = pts / model.cfg.r_small
    nbr = torch.randint(0, len(pts), (50, 16))
    q = torch.arange(50)
    ray = pts[q] / pts[q].norm(dim=1, keepdim=True)
    got = enc(enc.point_projection(xyz_r, inten[:, None]), xyz_r, q, nbr, ray)
    rel = xyz_r[nbr] - xyz_r[q][:, None]
    x = torch.cat([rel, inten[nbr][..., None]], -1)
    h = torch.relu(enc.first(x) + torch.einsum("qki,qi->qk", rel, ray)[..., None] * enc.ray)
    for layer in enc.mid:
        h = torch.relu(layer(h))
    want = torch.relu(enc.last(h)).amax(1)
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)


def test_flops_count(model):
    c = DenoiseNetConfig()
    per_pair = 3 * 16 + 16 + 16 * 64 + 64 * 256
    assert DenoiseNet().flops_per_point() > 2 * 32 * per_pair
    assert model.flops_per_point() < DenoiseNet().flops_per_point()
    assert c.k_small == c.k_large == 16 and c.widths == [16, 64, 256]


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory, model):
    path = tmp_path_factory.mktemp("ck") / "dnet.pt"
    atomic_save({"model_name": "DenoiseNet", "model_config": model.config_dict(),
                 "model": model.state_dict()}, path)  # fmt: skip
    return path


ALL = [NoDenoiser(), SOR(), ROR(), DROR()]


@pytest.mark.parametrize("make", [lambda c: DNetDenoiser(c), *[lambda c, d=d: d for d in ALL]])
def test_bad_inputs_every_denoiser(make, ckpt):
    den = make(ckpt)
    for n in (0, 1):
        res = den(street(10)[:n])
        assert res.kept.shape == (n,) and len(res.points) == res.kept.sum()
    pts = street(400)
    dup = np.r_[pts, pts[:200]]  # exact duplicates
    res = den(dup)
    assert res.kept.shape == (len(dup),) and np.isfinite(res.points).all()
    nan = pts.copy()
    nan[::7, :3] = np.nan
    res = den(nan)
    assert not res.kept[::7].any() and np.isfinite(res.points).all()
    with pytest.raises(ValueError, match="shape"):
        den(np.zeros((5, 2)))


def hand_set_dnet(r0: float) -> DenoiseNet:
    """A D-Net whose head ignores the learned features: logit = range - ``r0`` (metres),
    displacement = (max_disp / 2, 0, 0), normal = +z."""
    torch.manual_seed(0)
    net = DenoiseNet({**SMALL, "head": []}).eval()
    last = net.head[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
        last.weight[6, net.cfg.lstm_hidden] = net.cfg.range_scale  # the head sees range / scale
        last.bias[6] = -r0
        last.bias[0] = math.atanh(0.5)  # tanh(.) * max_disp = max_disp / 2
        last.bias[5] = 1.0
    return net


def test_dnet_removes_points_by_logit_and_moves_the_kept(tmp_path):
    r0, threshold = 6.0, 0.5
    net = hand_set_dnet(r0)
    state = {f"model.{k}": v for k, v in net.state_dict().items()}  # a training task's layout
    path = tmp_path / "hand.pt"
    atomic_save({"model_name": "DenoiseNet", "model_config": net.config_dict(), "model": state},
                path)  # fmt: skip
    pts = street(300)
    dist = np.linalg.norm(pts[:, :3], axis=1)
    off_boundary = np.abs(dist - r0 - threshold) > 1e-3
    pts, dist = pts[off_boundary], dist[off_boundary]
    want = dist <= r0 + threshold  # logit <= threshold is kept
    assert 0.2 < want.mean() < 0.8
    shift = np.array([net.cfg.max_disp / 2, 0.0, 0.0])
    den = DNetDenoiser(path, threshold=threshold)
    res = den(pts)
    np.testing.assert_array_equal(res.kept, want)
    np.testing.assert_allclose(res.points[:, :3], pts[want, :3] + shift, atol=1e-6)
    np.testing.assert_array_equal(res.points[:, 3], pts[want, 3])  # intensity passes
    np.testing.assert_allclose(res.score, dist - r0, atol=1e-4)
    origin = np.array([100.0, -50.0, 3.0])
    shifted = pts.copy()
    shifted[:, :3] += origin
    res2 = den(shifted, origin=origin)  # same cloud in another frame, sensor given
    np.testing.assert_array_equal(res2.kept, want)
    np.testing.assert_allclose(res2.points[:, :3], shifted[want, :3] + shift, atol=1e-4)
    still = DNetDenoiser(path, threshold=threshold, move=False)(pts)
    np.testing.assert_array_equal(still.points, pts[want])


def test_dense_clouds_are_decided_per_voxel_at_the_training_density(tmp_path, model):
    """voxel_m="checkpoint" reads the run's data.voxel_m: a cloud already thinned at it runs as
    it is (bit for bit the voxel_m=None result); a raw cloud with several points per voxel goes
    to the network as one point per voxel, each point taking its voxel's decision and shift."""
    from dlc.geometry.voxel import voxel_downsample_indices, voxel_representatives

    path = tmp_path / "vox.pt"
    atomic_save({"model_name": "DenoiseNet", "model_config": model.config_dict(),
                 "model": model.state_dict(), "config": {"data": {"voxel_m": 0.2}}},
                path)  # fmt: skip
    thinned = street(2000, seed=3)
    thinned = thinned[voxel_downsample_indices(thinned, 0.2)]
    plain = DNetDenoiser(path, threshold=0.0)
    per_voxel = DNetDenoiser(path, threshold=0.0, voxel_m="checkpoint")
    assert per_voxel.voxel_m == 0.2 and plain.voxel_m is None
    a, b = plain(thinned), per_voxel(thinned)
    np.testing.assert_array_equal(a.kept, b.kept)
    np.testing.assert_array_equal(a.points, b.points)
    dense = street(6000, seed=4)
    reps, owner = voxel_representatives(dense, 0.2)
    assert len(reps) < len(dense) and np.array_equal(np.floor(dense[reps[owner], :3] / 0.2),
                                                     np.floor(dense[:, :3] / 0.2))  # fmt: skip
    res = per_voxel(dense)
    alone = plain(dense[reps])
    np.testing.assert_array_equal(res.kept, alone.kept[owner])
    np.testing.assert_allclose(res.score, alone.score[owner])
    moved = DNetDenoiser(path, threshold=np.inf, voxel_m=0.2)(dense)  # keeps every point
    shift = DNetDenoiser(path, threshold=np.inf)(dense[reps]).points[:, :3] - dense[reps, :3]
    np.testing.assert_allclose(moved.points[:, :3], dense[:, :3] + shift[owner], atol=1e-6)
    with pytest.raises(ConfigError, match="denoiser.voxel_m"):
        DNetDenoiser(path, voxel_m=-1)


def test_large_cloud_in_chunks(ckpt):
    den = DNetDenoiser(ckpt, chunk=256)
    pts = street(6000)  # 9000 points, 36 chunks
    res = den(pts)
    assert res.kept.shape == (len(pts),)


def test_checkpoint_mismatch_errors(tmp_path, model):
    other = tmp_path / "other.pt"
    atomic_save({"model_name": "LCNet", "model_config": {}, "model": {}}, other)
    with pytest.raises(DataError, match="LCNet"):
        DNetDenoiser(other)
    cfg = {**model.config_dict(), "lstm_hidden": 32}
    wrong = tmp_path / "wrong.pt"
    atomic_save(
        {"model_name": "DenoiseNet", "model_config": cfg, "model": model.state_dict()}, wrong
    )
    with pytest.raises(DataError, match="shape mismatch.*lstm"):
        DNetDenoiser(wrong)
    bad_cfg = tmp_path / "badcfg.pt"
    atomic_save({"model_name": "DenoiseNet", "model_config": {"depth": 3}, "model": {}}, bad_cfg)
    with pytest.raises(DataError, match="model_config"):
        DNetDenoiser(bad_cfg)


def test_classical_filters_remove_isolated_points():
    pts = street(8000)  # ~60 points / m^2
    rng = np.random.default_rng(1)
    outl = np.c_[rng.uniform(-8, 8, (20, 2)), rng.uniform(3, 6, 20), np.zeros(20)].astype(
        np.float32
    )
    cloud = np.r_[pts, outl]
    for den in (SOR(), ROR(), DROR(alpha_deg=2.0)):  # DROR tuned to this cloud's spacing
        res = den(cloud)
        assert not res.kept[-20:].any(), den.name
        assert res.kept[:-20].mean() > 0.9, den.name


def test_dror_radius_grows_with_range():
    d = DROR(alpha_deg=0.2, beta=3.0, r_min=0.04)
    r = d.radii(np.array([[1.0, 0, 0], [50.0, 0, 0]]))
    assert r[0] == pytest.approx(0.04) and r[1] == pytest.approx(3 * 50 * np.deg2rad(0.2))
