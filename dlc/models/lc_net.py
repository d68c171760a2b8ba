"""LC-Net: a Siamese encoder with a pair head for loop closure (overlap + relative yaw).

Shared encoder (``range`` or ``point``, :mod:`dlc.models.encoders`) -> column features
``F (B, D, W)``, L2-normalised per column. From them:

- a yaw-invariant global descriptor ``g`` (mean- and max-pooling over columns -> linear ->
  L2 norm) used for kNN retrieval in the keyframe database;
- the pair head: the circular cross-correlation ``c[s] = 1/W sum_u <Fq[:, u], Fc[:, u - s]>``
  gives the yaw logits over ``W`` bins (bin ``s`` = yaw ``s * 360 / W`` degrees, the candidate's
  heading in the query frame) and, with ``<gq, gc>``, the overlap logit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from dlc.models.encoders import build_encoder


@dataclass
class LCNetConfig:
    """Model hyper-parameters (stored in checkpoints; a mismatch is refused on load)."""

    encoder: str = "range"  # range | point
    rows: int = 16  # range image (encoder=range)
    cols: int = 180
    channels: list[str] = field(default_factory=lambda: ["range", "height", "intensity", "mask"])
    widths: list[int] = field(default_factory=lambda: [16, 32, 64, 64])
    width_downsample: int = 1
    num_points: int = 2048  # encoder=point
    point_columns: int = 90
    knn: int = 16
    descriptor_dim: int = 128
    max_range: float = 80.0
    # which return of a range-image pixel the network sees (dlc.loop.range_image.RangeProjection)
    pixel_return: str = "closest"

    def to_dict(self) -> dict:
        return asdict(self)


class LCNet(nn.Module):
    """See the module docstring. Inputs: range images ``(B, C, H, W)`` or points ``(B, N, 4)``."""

    def __init__(self, cfg: LCNetConfig | dict | None = None):
        super().__init__()
        if isinstance(cfg, dict):
            cfg = LCNetConfig(**cfg)
        self.cfg = cfg = cfg or LCNetConfig()
        if cfg.encoder == "range":
            self.encoder = build_encoder(
                "range",
                in_channels=len(cfg.channels),
                widths=tuple(cfg.widths),
                width_downsample=cfg.width_downsample,
            )
        else:
            self.encoder = build_encoder(
                "point",
                columns=cfg.point_columns,
                widths=tuple(cfg.widths[1:]) or (64,),
                k=cfg.knn,
                max_range=cfg.max_range,
            )
        d = self.encoder.out_channels
        self.desc = nn.Linear(2 * d, cfg.descriptor_dim)
        self.log_temp = nn.Parameter(torch.tensor(math.log(20.0)))
        self.head = nn.Sequential(nn.Linear(4, 32), nn.LeakyReLU(0.1), nn.Linear(32, 1))

    @property
    def yaw_bins(self) -> int:
        if self.cfg.encoder == "range":
            return self.cfg.cols // 2**self.cfg.width_downsample
        return self.cfg.point_columns

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Column features ``(B, D, W)`` (unit columns) and descriptors ``(B, descriptor_dim)``."""
        f = self.encoder(x)
        g = torch.cat([f.mean(dim=2), f.amax(dim=2)], dim=1)
        g = F.normalize(self.desc(g), dim=1)
        return F.normalize(f, dim=1), g

    def pair(
        self, fq: torch.Tensor, gq: torch.Tensor, fc: torch.Tensor, gc: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Pair head: ``overlap_logit (B,)``, ``yaw_logits (B, W)``, ``yaw (B,)`` radians."""
        w = fq.shape[-1]
        corr = (
            torch.fft.irfft(
                (torch.fft.rfft(fq, dim=-1) * torch.fft.rfft(fc, dim=-1).conj()).sum(1), n=w, dim=-1
            )
            / w
        )  # corr[s] = 1/W sum_u <fq[u], fc[u - s]>
        yaw_logits = corr * self.log_temp.exp()
        cmax = corr.amax(-1)
        cmean = corr.mean(-1)
        sim = (gq * gc).sum(-1)
        logit = self.head(torch.stack([sim, cmax, cmean, cmax - cmean], -1)).squeeze(-1)
        return {
            "overlap_logit": logit,
            "yaw_logits": yaw_logits,
            "yaw": soft_argmax_yaw(yaw_logits),
        }

    def forward(self, query: torch.Tensor, cand: torch.Tensor) -> dict[str, torch.Tensor]:
        both = torch.cat([query, cand], 0)
        f, g = self.encode(both)
        b = query.shape[0]
        out = self.pair(f[:b], g[:b], f[b:], g[b:])
        out["desc_q"], out["desc_c"] = g[:b], g[b:]
        return out


def bin_angles(n_bins: int, device=None) -> torch.Tensor:
    """Yaw (radians) of each bin: ``s * 2 pi / n_bins``."""
    return torch.arange(n_bins, device=device, dtype=torch.float32) * (2 * math.pi / n_bins)


def soft_argmax_yaw(logits: torch.Tensor) -> torch.Tensor:
    """Circular soft-argmax of yaw logits ``(B, W)`` -> radians in (-pi, pi]."""
    p = logits.softmax(-1)
    ang = bin_angles(logits.shape[-1], logits.device)
    return torch.atan2((p * ang.sin()).sum(-1), (p * ang.cos()).sum(-1))
