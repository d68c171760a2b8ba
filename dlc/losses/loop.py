"""LC-Net losses: ``L_ce`` (overlap classification) and ``L_reg`` (circular yaw regression).

``L_reg`` is a cross-entropy of the yaw logits over ``W`` bins against a wrapped Gaussian
centred on the ground-truth yaw (``sigma_bins`` wide), computed with the circular distance so
that 359 deg and 1 deg are 2 deg apart. It is taken over positive pairs only.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from dlc.models.lc_net import bin_angles


def wrap(a: torch.Tensor) -> torch.Tensor:
    """Wrap radians to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def yaw_target(yaw: torch.Tensor, n_bins: int, sigma_bins: float = 1.0) -> torch.Tensor:
    """Wrapped-Gaussian target distribution ``(B, n_bins)`` around ``yaw (B,)`` radians."""
    ang = bin_angles(n_bins, yaw.device)
    d = wrap(ang[None, :] - yaw[:, None]) / (2 * math.pi / n_bins)
    t = torch.exp(-0.5 * (d / sigma_bins) ** 2)
    return t / t.sum(-1, keepdim=True)


def yaw_loss(logits: torch.Tensor, yaw: torch.Tensor, sigma_bins: float = 1.0) -> torch.Tensor:
    """Mean cross-entropy of ``logits (B, W)`` against :func:`yaw_target` (0 for B = 0)."""
    if logits.shape[0] == 0:
        return logits.sum() * 0.0
    t = yaw_target(yaw, logits.shape[-1], sigma_bins)
    return -(t * logits.log_softmax(-1)).sum(-1).mean()


def yaw_error_deg(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """Absolute circular yaw error in degrees."""
    return torch.rad2deg(wrap(pred - gt).abs())


def loop_loss(
    out: dict[str, torch.Tensor],
    label: torch.Tensor,
    yaw: torch.Tensor,
    w_ce: float = 1.0,
    w_reg: float = 1.0,
    sigma_bins: float = 1.0,
) -> dict[str, torch.Tensor]:
    """``loss = w_ce * L_ce + w_reg * L_reg`` and the terms (``ce``, ``reg``, ``yaw_err``).

    ``label`` is 1 for overlapping pairs; ``yaw`` (radians) counts for those only.
    """
    ce = F.binary_cross_entropy_with_logits(out["overlap_logit"], label.float())
    pos = label > 0.5
    reg = yaw_loss(out["yaw_logits"][pos], yaw[pos], sigma_bins)
    loss = w_ce * ce + w_reg * reg
    with torch.no_grad():
        err = yaw_error_deg(out["yaw"][pos], yaw[pos]).mean() if pos.any() else ce * 0
    return {"loss": loss, "ce": ce.detach(), "reg": reg.detach(), "yaw_err_deg": err}
