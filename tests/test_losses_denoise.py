import math

import pytest
import torch

from dlc.losses import DenoiseLoss, geo_loss, normal_loss, outlier_loss, repulsion_loss

T = lambda x: torch.tensor(x, dtype=torch.float64)[None]  # noqa: E731 - batch of one


def test_geo_hand_computed():
    pred, gt = T([[0, 0, 0], [1, 0, 0]]), T([[0, 0, 0]])
    e = 1 - math.exp(-1)
    assert geo_loss(pred, gt).item() == pytest.approx(e, abs=1e-5)  # 0/2 + e/1 (DESIGN form)
    assert geo_loss(pred, gt, normalize="mean").item() == pytest.approx(e / 2, abs=1e-5)
    # sigma of the nearest gt point weights the prediction side
    assert geo_loss(pred, gt, T([0.5])).item() == pytest.approx(0.5 * e, abs=1e-5)
    # gt side: a gt point 2 m from every prediction
    gt2 = T([[0, 0, 0], [0, 2, 0]])
    # gt term: (0 + (1-e^-2)) / |P*|=2 ; pred term: (0 + (1 - e^-1)) / |P_gt|=2
    want = (1 - math.exp(-2)) / 2 + e / 2
    assert geo_loss(pred, gt2).item() == pytest.approx(want, abs=1e-5)


def test_geo_masks_ignore_padding_and_noise():
    pred = T([[0, 0, 0], [1, 0, 0], [50, 50, 50]])
    gt = T([[0, 0, 0], [-9, -9, -9]])
    pm = torch.tensor([[True, True, False]])
    gm = torch.tensor([[True, False]])
    e = 1 - math.exp(-1)
    assert geo_loss(pred, gt, pred_mask=pm, gt_mask=gm).item() == pytest.approx(e, abs=1e-5)


def test_repulsion_hand_computed():
    pred = T([[0, 0, 0], [0.1, 0, 0], [5, 0, 0]])
    got = repulsion_loss(pred, k=1, lam=100.0)
    assert got.item() == pytest.approx(2 * math.exp(-1) / 3, rel=1e-6)
    # masked point neither counts nor repels
    m = torch.tensor([[True, False, True]])
    assert repulsion_loss(pred, k=1, lam=100.0, mask=m).item() == pytest.approx(0.0, abs=1e-9)


def test_normal_and_outlier_hand_computed():
    n = T([[0, 0, 1], [1, 0, 0]])
    g = T([[0, 0, -1], [0, 0, 1]])
    assert normal_loss(n, g).item() == pytest.approx(1.0)  # (0 + 2) / 2: sign-invariant
    logit, target = T([0.0, 0.0]), T([1.0, 0.0])
    assert outlier_loss(logit, target).item() == pytest.approx(math.log(2))
    assert outlier_loss(logit, target, pos_weight=3.0).item() == pytest.approx(2 * math.log(2))


def test_gradcheck_double():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(2, 6, 3, dtype=torch.float64, generator=g, requires_grad=True)
    gt = torch.randn(2, 5, 3, dtype=torch.float64, generator=g, requires_grad=True)
    sigma = torch.rand(2, 5, dtype=torch.float64, generator=g) + 0.5
    assert torch.autograd.gradcheck(lambda p, q: geo_loss(p, q, sigma), (pred, gt))
    assert torch.autograd.gradcheck(lambda p: repulsion_loss(p, k=2, lam=0.7), (pred,))
    unit = torch.nn.functional.normalize
    n = unit(torch.randn(2, 6, 3, dtype=torch.float64, generator=g), dim=2).requires_grad_(True)
    ng = unit(torch.randn(2, 6, 3, dtype=torch.float64, generator=g), dim=2)
    assert torch.autograd.gradcheck(lambda a: normal_loss(a, ng), (n,))
    logit = torch.randn(2, 6, dtype=torch.float64, generator=g, requires_grad=True)
    tgt = (torch.rand(2, 6, generator=g) > 0.5).double()
    assert torch.autograd.gradcheck(lambda x: outlier_loss(x, tgt, pos_weight=2.0), (logit,))


def test_combined_loss_weights_and_ablation():
    pred = {"points": T([[0, 0, 0], [1, 0, 0]]), "normal": T([[0, 0, 1], [0, 0, 1]]),
            "logit": T([0.0, 0.0])}  # fmt: skip
    batch = {"gt": T([[0, 0, 0]]), "noise": T([0.0, 1.0]), "normal_gt": T([[0, 0, 1], [1, 0, 0]])}
    full = DenoiseLoss({"rep": 0.0})(pred, batch)
    # geo on inliers only: the noise point at x=1 is not pulled -> 0
    assert full["geo"].item() == pytest.approx(0.0, abs=1e-5)
    assert full["normal"].item() == pytest.approx(0.0, abs=1e-9)  # only the inlier counts
    assert full["loss"].item() == pytest.approx(full["outlier"].item(), abs=1e-5)
    no_geo = DenoiseLoss({"geo": 0.0})(pred, batch)
    assert "geo" not in no_geo and "rep" in no_geo
    with pytest.raises(ValueError, match="zero"):
        DenoiseLoss({"geo": 0, "rep": 0, "normal": 0, "outlier": 0})(pred, batch)
    with pytest.raises(ValueError, match="unknown loss"):
        DenoiseLoss({"chamfer": 1.0})
