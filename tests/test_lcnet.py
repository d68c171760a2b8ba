"""LC-Net: yaw loss at the wrap-around, yaw equivariance, training lowers the loss, the
detector's retrieval and its clear errors."""

import math
from functools import partial

import numpy as np
import pytest
import torch

from dlc.errors import DataError
from dlc.geometry.se3 import make_pose
from dlc.keyframes import Keyframe
from dlc.loop.lcnet import LCNetDetector
from dlc.loop.range_image import RangeProjection
from dlc.losses.loop import loop_loss, yaw_error_deg, yaw_loss
from dlc.models.lc_net import LCNet, LCNetConfig, soft_argmax_yaw
from dlc.train.loopnet_task import LoopNetTask


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Tiny tensors: one thread avoids OpenMP spinning on the shared 2-core machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


SMALL = dict(
    rows=16, cols=120, widths=[8, 16, 16], width_downsample=1, descriptor_dim=32,
    channels=["range", "intensity", "mask"],
)  # fmt: skip


def _peaked(n_bins: int, yaw_deg: float) -> torch.Tensor:
    """Von Mises shaped logits peaked at ``yaw_deg``."""
    ang = torch.arange(n_bins) * (2 * math.pi / n_bins)
    return (20.0 * torch.cos(ang - math.radians(yaw_deg)))[None]


def test_yaw_loss_is_circular_at_the_wrap_around():
    n = 90  # 4 deg bins
    # Prediction at 0 deg; ground truth at -2 deg (= 358 deg) and +2 deg: the same loss.
    near_wrap = yaw_loss(_peaked(n, 0.0), torch.tensor([math.radians(-2.0)]))
    near = yaw_loss(_peaked(n, 0.0), torch.tensor([math.radians(2.0)]))
    far = yaw_loss(_peaked(n, 0.0), torch.tensor([math.radians(90.0)]))
    assert near_wrap.item() == pytest.approx(near.item(), rel=1e-5)
    assert far.item() > 10 * near.item()
    # Prediction at 356 deg (the last bin) vs ground truth +179.9 / -179.9 deg.
    a = yaw_loss(_peaked(n, 180.0), torch.tensor([math.radians(179.9)]))
    b = yaw_loss(_peaked(n, 180.0), torch.tensor([math.radians(-179.9)]))
    assert a.item() == pytest.approx(b.item(), rel=1e-3)
    # Soft-argmax and the error metric wrap too.
    yaw = soft_argmax_yaw(_peaked(n, 356.0))
    assert yaw_error_deg(yaw, torch.tensor([math.radians(-4.0)])).item() < 0.5
    assert yaw_error_deg(torch.tensor([3.1]), torch.tensor([-3.1])).item() == pytest.approx(
        math.degrees(2 * math.pi - 6.2), abs=1e-4
    )


def test_rolled_range_image_gives_the_yaw_and_the_same_descriptor():
    torch.manual_seed(0)
    model = LCNet(LCNetConfig(**SMALL)).eval()
    x = torch.rand(2, 3, 16, 120)
    shift = 30  # columns of 3 deg = 90 deg; a multiple of the width stride
    with torch.no_grad():
        out = model(torch.roll(x, shift, dims=-1), x)
        _, g1 = model.encode(x)
        _, g2 = model.encode(torch.roll(x, shift, dims=-1))
    assert out["yaw_logits"].argmax(-1).tolist() == [shift // 2] * 2
    assert torch.allclose(g1, g2, atol=1e-5)


def _toy_batch(n: int = 12, seed: int = 0, rows: int = 8, cols: int = 60) -> dict:
    """Positives: the query is the candidate rolled (yaw known); negatives: unrelated images."""
    g = torch.Generator().manual_seed(seed)
    cand = torch.rand(n, 3, rows, cols, generator=g)
    shifts = torch.randint(0, cols // 2, (n,), generator=g) * 2
    label = (torch.arange(n) % 2 == 0).float()
    query = torch.stack(
        [torch.roll(c, int(s), -1) if lab else torch.rand(3, rows, cols, generator=g)
         for c, s, lab in zip(cand, shifts, label, strict=True)]
    )  # fmt: skip
    yaw = torch.remainder(shifts.float() * (2 * math.pi / cols) + math.pi, 2 * math.pi) - math.pi
    return {"query": query, "cand": cand, "label": label, "yaw": yaw}


def test_a_few_training_steps_lower_the_loss():
    torch.manual_seed(0)
    proj = RangeProjection(rows=8, cols=60)
    tiny = {**SMALL, "rows": 8, "cols": 60, "widths": [8, 16]}
    loss = partial(loop_loss, w_ce=1.0, w_reg=1.0, sigma_bins=1.0)  # configs/train/loopnet/loss
    task = LoopNetTask(LCNetConfig(**tiny), loss, proj)
    opt = torch.optim.Adam(task.parameters(), lr=3e-3)
    batch = _toy_batch()
    losses = []
    for _ in range(20):
        out = task.training_step(batch)
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        losses.append(out["loss"].item())
    assert np.mean(losses[-3:]) < 0.6 * np.mean(losses[:3])
    task.eval()
    with torch.no_grad():
        metrics = task.validation_step(batch)
    assert metrics["yaw_err_deg"] < 20 and metrics["ap"] > 0.8
    # Switching a term off: it no longer counts in the loss.
    out = task.model(batch["query"], batch["cand"])
    terms = loop_loss(out, batch["label"], batch["yaw"], w_ce=0.0, w_reg=1.0)
    assert terms["loss"].item() == pytest.approx(terms["reg"].item(), rel=1e-5)


def _cloud(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    r = rng.uniform(3, 40, n)
    az = rng.uniform(-np.pi, np.pi, n)
    z = rng.uniform(-1.7, 3.0, n)
    return np.stack([r * np.cos(az), r * np.sin(az), z, rng.uniform(0, 1, n)], 1).astype("f4")


def test_detector_describes_keyframes_as_the_checkpoint_was_trained():
    """context_m=auto follows the checkpoint's setting: a checkpoint trained without context
    never gets it, one trained with auto gets 40 m on a narrow field of view only."""
    from dlc.loop.context import NARROW_FOV_CONTEXT_M
    from dlc.loop.lcnet import trained_context

    cfg = LCNetConfig(**SMALL)
    proj = RangeProjection(rows=16, cols=120, fov_up_deg=10.0, fov_down_deg=-30.0)
    livox = {"name": "livox_avia", "rows": 6, "fov_up_deg": 38.6, "fov_down_deg": -38.6,
             "fov_h_deg": 70.4}  # fmt: skip

    def det(**kw):
        return LCNetDetector(model=LCNet(cfg), train_projection=proj, sensor=livox, **kw)

    assert det().context_m == 0.0  # a model passed in: trained on keyframes alone by default
    assert det(trained_context_m="auto").context_m == NARROW_FOV_CONTEXT_M
    assert det(trained_context_m="auto", context_m=12).context_m == 12.0  # an override wins
    assert trained_context({"model_config": {"rows": 16}}) == 0.0  # older checkpoints
    assert trained_context({"model_config": {"context_m": "auto"}}) == "auto"


def test_detector_retrieval_exclusion_and_errors(tmp_path):
    torch.manual_seed(0)
    cfg = LCNetConfig(**SMALL)
    proj = RangeProjection(rows=16, cols=120, fov_up_deg=10.0, fov_down_deg=-30.0)
    det = LCNetDetector(model=LCNet(cfg), train_projection=proj, min_time_gap_s=25.0,
                        min_travelled_m=5.0, num_candidates=3)  # fmt: skip
    rng = np.random.default_rng(0)
    clouds = [_cloud(rng) for _ in range(6)]

    def at(i: int, cloud: np.ndarray, kid: int | None = None) -> Keyframe:
        # keyframe every 10 s and 3 m along x
        pose = make_pose(np.eye(3), [3.0 * i, 0.0, 0.0])
        return Keyframe.of_cloud(i if kid is None else kid, pose, cloud, time=10.0 * i)

    assert det.query(at(0, clouds[0])) == []  # empty database
    for i, c in enumerate(clouds):
        det.add(at(i, c))
    det.add(at(6, clouds[0][:10], kid=99))  # too few points: no descriptor
    out = det.query(at(7, clouds[1], kid=100), k=3)  # 70 s, 21 m
    assert 1 <= len(out) <= 3
    # 5 (20 s back) and 99 are too recent; 5 m of travel alone would allow 5
    assert all(c.candidate_id in (0, 1, 2, 3, 4) for c in out)
    assert 1 in [c.candidate_id for c in out]  # the same cloud: descriptor distance 0
    # told which keyframes it may match (the SLAM loop's drift gate): only those, all ranked
    plain = LCNetDetector(model=LCNet(cfg), train_projection=proj, min_time_gap_s=25.0,
                          min_travelled_m=5.0, num_candidates=1, refine=False,
                          heading_tolerance_deg=None)  # fmt: skip
    for i, c in enumerate(clouds):
        plain.add(at(i, c))
    plain.add(at(6, clouds[0][:10], kid=99))
    gated = plain.query(at(7, clouds[1], kid=100), k=5, within=[3, 4, 5, 99, 1234])
    # beyond the one-candidate shortlist; 5 too recent, 99 empty, 1234 unknown
    assert sorted(c.candidate_id for c in gated) == [3, 4]
    assert plain.query(at(7, clouds[1], kid=100), within=[5]) == []
    # A checkpoint for another range-image size is refused clearly.
    from dlc.checkpoint import atomic_save

    ckpt = {"model": LCNet(cfg).state_dict(), "model_name": "lc_net",
            "model_config": {**cfg.to_dict(), "projection": proj.to_dict()}}  # fmt: skip
    atomic_save(ckpt, tmp_path / "lc.pt")
    with pytest.raises(DataError, match="trained for a 16x120 range image"):
        LCNetDetector(checkpoint=tmp_path / "lc.pt", rows=64, cols=900)
    ok = LCNetDetector(
        checkpoint=tmp_path / "lc.pt", sensor={"rows": 64, "fov_up_deg": 2.0, "fov_down_deg": -24.8}
    )
    narrow = _cloud(rng)
    narrow[:, 2] = np.abs(narrow[:, 2]) * 20 + 20  # far above a -24.8..2 deg field of view
    with pytest.raises(DataError, match="sensor projection"):
        ok.add(Keyframe.of_cloud(0, np.eye(4), narrow))


def test_narrow_field_of_view_gets_its_own_checkpoint(tmp_path):
    """narrow_fov_checkpoint serves sensors whose horizontal field of view is narrow: chosen
    from the sensor config's fov_h_deg at once, else on the first keyframe's azimuth coverage;
    its recorded context setting (auto) then gives the trailing context."""
    from dlc.checkpoint import atomic_save
    from dlc.loop.context import NARROW_FOV_CONTEXT_M

    torch.manual_seed(0)
    cfg = LCNetConfig(**SMALL)
    proj = RangeProjection(rows=16, cols=120, fov_up_deg=10.0, fov_down_deg=-30.0)
    for name, context in (("wide.pt", 0.0), ("narrow.pt", "auto")):
        atomic_save({"model": LCNet(cfg).state_dict(), "model_name": "lc_net",
                     "model_config": {**cfg.to_dict(), "projection": proj.to_dict(),
                                      "context_m": context}}, tmp_path / name)  # fmt: skip
    kw = dict(checkpoint=tmp_path / "wide.pt", narrow_fov_checkpoint=tmp_path / "narrow.pt")
    elevation = {"rows": 16, "fov_up_deg": 10.0, "fov_down_deg": -30.0}
    livox = LCNetDetector(sensor={**elevation, "fov_h_deg": 70.4}, **kw)
    assert livox.checkpoint.name == "narrow.pt" and livox.context_m == NARROW_FOV_CONTEXT_M
    spinning = LCNetDetector(sensor={**elevation, "fov_h_deg": 360.0}, **kw)
    assert spinning.checkpoint.name == "wide.pt" and spinning.context_m == 0.0
    # no fov_h_deg: decided on the first keyframe (an empty one waits for the next)
    rng = np.random.default_rng(0)
    cloud = _cloud(rng)
    wedge = cloud[np.abs(np.arctan2(cloud[:, 1], cloud[:, 0])) < np.deg2rad(35.0)]
    for points, expected, context in ((wedge, "narrow.pt", NARROW_FOV_CONTEXT_M),
                                      (cloud, "wide.pt", 0.0)):  # fmt: skip
        det = LCNetDetector(sensor=elevation, **kw)
        assert det.model is None
        det.add(Keyframe.of_cloud(0, np.eye(4), points[:10]))  # too few points: no decision
        assert det.model is None
        det.add(Keyframe.of_cloud(1, np.eye(4), points, time=1.0))
        assert det.checkpoint.name == expected and det.context_m == context
        assert len(det._db.index.vectors()) == 2  # the empty keyframe kept its database place
        assert len(det._start_db.index.vectors()) == 0  # start_alone is off by default


def test_pair_dataset_labels_and_yaw_augmentation():
    from dlc.data.loop_pairs import KeyframeBank, LoopPairDataset
    from dlc.geometry.se3 import make_pose, rotz

    rng = np.random.default_rng(0)
    poses = np.stack([make_pose(rotz(a), np.array([x, 0.0, 0.0]))
                      for a, x in [(0.0, 0.0), (0.5, 1.0), (0.0, 10.0), (0.0, 60.0)]])  # fmt: skip
    bank = KeyframeBank(
        name="t", frame_ids=np.arange(4), poses=poses, times=np.arange(4) * 50.0,
        inputs=rng.random((4, 3, 8, 60)).astype(np.float16),
        pairs=np.array([[0, 1], [0, 2]]), overlaps=np.array([0.8, 0.6], np.float32),
        yaws=np.array([0.5, 0.0], np.float32),
    )  # fmt: skip
    pos = LoopPairDataset([bank], "range", yaw_cols=60, epoch_size=8, pos_fraction=1.0)
    assert pos.pos[0].tolist() == [0] and pos.hard[0].tolist() == [1]  # 10 m: a hard negative
    for i in range(8):
        item = pos[i]
        assert item["label"].item() == 1.0
        shift = int(round(float(item["yaw"] - 0.5) * 60 / (2 * np.pi))) % 60
        expect = np.roll(bank.inputs[0].astype(np.float32), shift, axis=-1)
        assert np.array_equal(item["query"].numpy(), expect)
        assert np.array_equal(item["cand"].numpy(), bank.inputs[1].astype(np.float32))
    neg = LoopPairDataset([bank], "range", yaw_cols=60, epoch_size=8, pos_fraction=0.0,
                          hard_fraction=1.0)  # fmt: skip
    assert all(neg[i]["label"].item() == 0.0 for i in range(8))


def test_init_from_starts_training_from_a_checkpoint(tmp_path):
    """train.py's init_from (fine-tuning, experiment=narrow_fov): the task's network starts
    from the checkpoint's weights; a checkpoint of another model is refused by name."""
    from dlc.checkpoint import atomic_save
    from dlc.train.loopnet_task import LoopNetTask
    from dlc.train.run import init_weights

    cfg = LCNetConfig(**SMALL)
    proj = RangeProjection(rows=16, cols=120, fov_up_deg=10.0, fov_down_deg=-30.0)
    torch.manual_seed(1)
    source = LoopNetTask(cfg, loss=None, projection=proj)
    atomic_save({"model": source.model.state_dict(), "model_name": "lc_net",
                 "model_config": source.model_config()}, tmp_path / "lc.pt")  # fmt: skip
    torch.manual_seed(2)
    task = LoopNetTask(cfg, loss=None, projection=proj)
    assert not torch.equal(task.model.head[0].weight, source.model.head[0].weight)
    init_weights(task, tmp_path / "lc.pt")
    for name, value in source.model.state_dict().items():
        assert torch.equal(task.model.state_dict()[name], value), name
    atomic_save({"model": {}, "model_name": "DenoiseNet"}, tmp_path / "dn.pt")
    with pytest.raises(DataError, match="checkpoint is for model 'DenoiseNet', not 'lc_net'"):
        init_weights(task, tmp_path / "dn.pt")


def test_pair_dataset_draws_denoised_inputs_with_their_fraction():
    """``denoised_fraction``: each side of a pair comes from the bank's denoised inputs with
    that probability, independently; 0 (or a bank without them) gives the raw inputs only."""
    from dlc.data.loop_pairs import KeyframeBank, LoopPairDataset

    rng = np.random.default_rng(0)
    raw = rng.random((3, 2, 4, 12)).astype(np.float16)
    bank = KeyframeBank(
        name="t", frame_ids=np.arange(3), poses=np.stack([make_pose(np.eye(3), [x, 0, 0])
                                                         for x in (0.0, 1.0, 60.0)]),
        times=np.array([0.0, 50.0, 100.0]), inputs=raw, pairs=np.array([[1, 0]]),
        overlaps=np.array([0.9], np.float32), yaws=np.zeros(1, np.float32),
        denoised=-raw,  # negative: tells the two apart
    )  # fmt: skip
    kw = dict(encoder="range", yaw_cols=12, epoch_size=64, pos_fraction=1.0, yaw_augment=False)
    sides = {"query": [], "cand": []}
    for fraction, expect in ((0.0, {False}), (1.0, {True}), (0.5, {False, True})):
        data = LoopPairDataset([bank], denoised_fraction=fraction, **kw)
        for i in range(64):
            item = data[i]
            for side in sides:
                sides[side].append(bool((item[side] <= 0).all()))
        assert set(sides["query"][-64:]) == expect and set(sides["cand"][-64:]) == expect
    mixed = np.array([sides["query"][-64:], sides["cand"][-64:]])
    assert 0.3 < mixed.mean() < 0.7 and (mixed[0] != mixed[1]).any()  # drawn per side
    assert bank.subset(np.array([True, True, False]), "s").denoised.shape[0] == 2


def test_bank_denoised_inputs_are_the_cleaned_keyframes_and_cached_per_denoiser(tmp_path):
    """build_bank with a denoiser: its inputs of each keyframe cleaned first, cached under a
    key that changes with the denoiser's settings; the raw inputs stay those without one."""
    from test_denoise_data import write_tiny_sequence

    from dlc.data.loop_pairs import build_bank, denoiser_key
    from dlc.denoise.classical import ROR
    from dlc.loop.preprocess import Preprocessor

    write_tiny_sequence(tmp_path / "syn", "10", seed=0)
    cfg = LCNetConfig(**SMALL)
    proj = RangeProjection(rows=16, cols=120, fov_up_deg=10.0, fov_down_deg=-30.0)
    pre = Preprocessor(cfg, proj)
    kw = dict(min_distance=0.4, search_radius=5.0, revisit_gap_s=0.0, cache_dir=tmp_path / "c",
              progress=False)  # fmt: skip
    plain = build_bank(tmp_path / "syn", "10", pre, proj, **kw)
    assert plain.denoised is None
    strict = ROR(nb_points=30, radius=0.2)  # removes most of a sparse scan
    bank = build_bank(tmp_path / "syn", "10", pre, proj, denoiser=strict, **kw)
    assert np.array_equal(bank.inputs, plain.inputs)
    assert bank.denoised.shape == bank.inputs.shape
    assert (bank.denoised[:, -1] > 0).sum() < (bank.inputs[:, -1] > 0).sum()  # fewer pixels
    cached = sorted(p.name for p in (tmp_path / "c").glob("loopdenoised_*"))
    assert len(cached) == 1
    again = build_bank(tmp_path / "syn", "10", pre, proj, denoiser=strict, **kw)
    assert np.array_equal(again.denoised, bank.denoised)
    assert denoiser_key(ROR(nb_points=30, radius=0.2)) == denoiser_key(strict)
    assert denoiser_key(ROR(nb_points=3, radius=0.2)) != denoiser_key(strict)
