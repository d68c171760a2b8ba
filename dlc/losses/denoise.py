"""D-Net losses (DESIGN.md, method step 2): L_Geo, L_R, L_N and the outlier BCE.

Shapes are batched: predictions ``(B, N, 3)``, ground truth ``(B, M, 3)``, boolean masks
``(B, N)`` / ``(B, M)`` select the valid entries (padding, inliers). Distances in metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import nn
from torch.nn import functional as F

from dlc.errors import ConfigError


def _sq_dists(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``(B, N, M)`` squared distances (matmul form, clamped at 0)."""
    d2 = (a * a).sum(-1)[:, :, None] + (b * b).sum(-1)[:, None, :] - 2.0 * a @ b.transpose(1, 2)
    return d2.clamp_min(0.0)


def _mask(x: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    return (
        torch.ones(x.shape[:2], dtype=torch.bool, device=x.device) if mask is None else mask.bool()
    )


def geo_loss(
    pred: torch.Tensor,
    gt: torch.Tensor,
    sigma: torch.Tensor | None = None,
    pred_mask: torch.Tensor | None = None,
    gt_mask: torch.Tensor | None = None,
    normalize: str = "design",
    eps: float = 1e-12,
) -> torch.Tensor:
    """Curvature-weighted robust Chamfer L_Geo (mean over the batch).

    ``1/|P*| Σ_{p∈P_gt} σ_p (1 - e^{-min_{p*} ‖p - p*‖}) + 1/|P_gt| Σ_{p*∈P*} σ_{nn(p*)}
    (1 - e^{-min_p ‖p* - p‖})`` where ``σ`` (``(B, M)``, default 1) is the normalised
    curvature of the ground truth and ``nn(p*)`` the nearest ground-truth point.
    ``normalize="design"`` uses the normalisers exactly as written in DESIGN.md;
    ``"mean"`` divides each sum by its own count instead.
    """
    pm, gm = _mask(pred, pred_mask), _mask(gt, gt_mask)
    if sigma is None:
        sigma = torch.ones(gt.shape[:2], dtype=gt.dtype, device=gt.device)
    big = torch.finfo(pred.dtype).max / 4
    d2 = _sq_dists(pred, gt)
    d2 = d2.masked_fill(~pm[:, :, None], big).masked_fill(~gm[:, None, :], big)
    gt_min, _ = d2.min(dim=1)  # (B, M): nearest prediction of each gt point
    pred_min, nn_idx = d2.min(dim=2)  # (B, N)
    gt_term = (sigma * (1 - torch.exp(-torch.sqrt(gt_min + eps))) * gm).sum(1)
    sig_nn = torch.gather(sigma, 1, nn_idx)
    pred_term = (sig_nn * (1 - torch.exp(-torch.sqrt(pred_min + eps))) * pm).sum(1)
    n_pred = pm.sum(1).clamp_min(1).to(pred.dtype)
    n_gt = gm.sum(1).clamp_min(1).to(pred.dtype)
    if normalize == "design":
        loss = gt_term / n_pred + pred_term / n_gt
    elif normalize == "mean":
        loss = gt_term / n_gt + pred_term / n_pred
    else:
        raise ValueError(f"normalize must be 'design' or 'mean', got {normalize!r}")
    valid = (pm.any(1) & gm.any(1)).to(pred.dtype)
    return (loss * valid).sum() / valid.sum().clamp_min(1)


def repulsion_loss(
    pred: torch.Tensor, k: int = 4, lam: float = 100.0, mask: torch.Tensor | None = None
) -> torch.Tensor:
    """Repulsion L_R: ``Σ_i Σ_{j∈kNN(i)} exp(-λ ‖p*_i - p*_ij‖²)``, averaged over the valid
    points ``i`` (and the batch). ``λ`` in 1/m²."""
    m = _mask(pred, mask)
    big = torch.finfo(pred.dtype).max / 4
    d2 = _sq_dists(pred, pred)
    n = pred.shape[1]
    eye = torch.eye(n, dtype=torch.bool, device=pred.device)[None]
    d2 = d2.masked_fill(eye | ~m[:, None, :], big)
    kk = min(k, max(n - 1, 1))
    knn_d2, _ = torch.topk(d2, kk, dim=2, largest=False)
    terms = torch.exp(-lam * knn_d2).sum(-1)  # exp(-λ·big) = 0 for padding
    return (terms * m).sum() / m.sum().clamp_min(1)


def normal_loss(
    normal: torch.Tensor, normal_gt: torch.Tensor, mask: torch.Tensor | None = None
) -> torch.Tensor:
    """Sign-invariant L_N: mean over valid points of ``min(‖n - n_gt‖², ‖n + n_gt‖²)``."""
    m = _mask(normal, mask).to(normal.dtype)
    a = ((normal - normal_gt) ** 2).sum(-1)
    b = ((normal + normal_gt) ** 2).sum(-1)
    return (torch.minimum(a, b) * m).sum() / m.sum().clamp_min(1)


def outlier_loss(
    logit: torch.Tensor,
    target: torch.Tensor,
    mask: torch.Tensor | None = None,
    pos_weight: float = 1.0,
) -> torch.Tensor:
    """BCE of the outlier logit against ``target`` (1 = noise point), mean over valid points."""
    m = (
        _mask(logit[..., None], mask).to(logit.dtype)
        if mask is not None
        else torch.ones_like(logit)
    )
    pw = torch.as_tensor(pos_weight, dtype=logit.dtype, device=logit.device)
    bce = F.binary_cross_entropy_with_logits(
        logit, target.to(logit.dtype), pos_weight=pw, reduction="none"
    )
    return (bce * m).sum() / m.sum().clamp_min(1)


def distill_loss(
    logit: torch.Tensor, teacher_logit: torch.Tensor, temperature: float = 1.0
) -> torch.Tensor:
    """Knowledge distillation of the outlier decision: BCE of ``logit / T`` against the soft
    target ``sigmoid(teacher_logit / T)``, times ``T^2`` (Hinton et al. 2015), mean over points,
    less the target's own entropy: 0 exactly when the student's logits equal the teacher's.
    Points whose teacher logit is NaN have no target (maps the teacher is not trusted on, e.g.
    single scans: :class:`dlc.data.denoise_dataset.DenoisePatches`) and are left out."""
    t = float(temperature)
    teacher = teacher_logit.to(logit.dtype)
    known = torch.isfinite(teacher)
    if not bool(known.any()):
        return logit.sum() * 0.0
    teacher, student = teacher[known] / t, logit[known] / t
    target = torch.sigmoid(teacher)
    bce = F.binary_cross_entropy_with_logits(student, target)
    entropy = F.binary_cross_entropy_with_logits(teacher, target)
    return (bce - entropy) * t * t


class DenoiseLoss(nn.Module):
    """``L_den = w_geo L_Geo + w_rep L_R + w_normal L_N + w_outlier L_out + w_distill L_KD``.

    A zero weight skips the term (the ``loss=no_*`` ablations; ``distill`` is 0 unless a
    teacher is distilled, which needs ``teacher_logit`` in the batch: ``data.teacher``).
    ``geo_on_inliers``: the prediction side of L_Geo uses only points labelled clean (noise
    points are removed by the outlier head, not pulled onto surfaces).
    """

    def __init__(
        self,
        weights: Mapping[str, float] | None = None,
        rep_k: int = 4,
        rep_lambda: float = 100.0,
        geo_normalize: str = "design",
        geo_on_inliers: bool = True,
        outlier_pos_weight: float = 1.0,
        distill_temperature: float = 1.0,
    ):
        super().__init__()
        w = {"geo": 1.0, "rep": 0.01, "normal": 0.1, "outlier": 1.0, "distill": 0.0}
        unknown = set(weights or {}) - set(w)
        if unknown:
            raise ValueError(f"unknown loss weights {sorted(unknown)}; known {sorted(w)}")
        w.update({k: float(v) for k, v in (weights or {}).items()})
        self.weights = w
        self.rep_k, self.rep_lambda = rep_k, rep_lambda
        self.geo_normalize, self.geo_on_inliers = geo_normalize, geo_on_inliers
        self.outlier_pos_weight = outlier_pos_weight
        self.distill_temperature = distill_temperature

    def forward(self, out: Mapping[str, torch.Tensor], batch: Mapping[str, torch.Tensor]) -> dict:
        """``out``: ``points`` (B, N, 3), ``normal`` (B, N, 3), ``logit`` (B, N); ``batch``:
        ``gt`` (B, M, 3), ``gt_mask``, ``gt_sigma`` (B, M), ``noise`` (B, N) 0/1,
        ``normal_gt`` (B, N, 3). Returns ``loss`` and every weighted-in term (unweighted)."""
        terms: dict[str, torch.Tensor] = {}
        inlier = batch["noise"] < 0.5
        pmask = inlier if self.geo_on_inliers else None
        if self.weights["geo"]:
            terms["geo"] = geo_loss(
                out["points"],
                batch["gt"],
                batch.get("gt_sigma"),
                pmask,
                batch.get("gt_mask"),
                self.geo_normalize,
            )
        if self.weights["rep"]:
            terms["rep"] = repulsion_loss(out["points"], self.rep_k, self.rep_lambda, pmask)
        if self.weights["normal"]:
            terms["normal"] = normal_loss(out["normal"], batch["normal_gt"], inlier)
        if self.weights["outlier"]:
            terms["outlier"] = outlier_loss(
                out["logit"], batch["noise"], None, self.outlier_pos_weight
            )
        if self.weights["distill"]:
            if "teacher_logit" not in batch:
                raise ConfigError(
                    "loss.weights.distill > 0 needs the teacher's logits: set data.teacher to a"
                    " D-Net checkpoint (e.g. checkpoints/denoise_net.pt)"
                )
            terms["distill"] = distill_loss(
                out["logit"], batch["teacher_logit"], self.distill_temperature
            )
        if not terms:
            raise ValueError("every loss weight is zero: nothing to train")
        loss = sum(self.weights[k] * v for k, v in terms.items())
        return {"loss": loss, **terms}
