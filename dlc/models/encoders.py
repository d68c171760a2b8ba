"""LC-Net encoders: scan -> per-azimuth-column features ``(B, D, W)``.

Both encoders are (approximately) yaw-equivariant: rotating the scan by ``+yaw`` about z
circularly shifts the output columns by ``+yaw / 360 * W``. That is what lets the pair head
read the relative yaw off a circular correlation and build a yaw-invariant global descriptor
by pooling over columns.

- :class:`RangeImageEncoder` (``model.encoder=range``, the CPU default): 2-D convolutions over
  the range image, circular padding in azimuth, strided in elevation, max-pooled over rows.
- :class:`PointConvEncoder` (``model.encoder=point``, after the paper's FG-Conv): point
  convolutions over the kNN graph of the downsampled keyframe cloud, with neighbour offsets
  expressed in each point's cylindrical frame (radial, tangential, up) so the features do not
  change with yaw; per-point features are max-pooled into azimuth columns.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class CircularConv2d(nn.Module):
    """Conv2d with circular padding in width (azimuth) and zero padding in height."""

    def __init__(self, c_in: int, c_out: int, k: int = 3, stride: tuple[int, int] = (1, 1)):
        super().__init__()
        self.pad = k // 2
        self.conv = nn.Conv2d(c_in, c_out, k, stride=stride, bias=False)
        self.norm = nn.BatchNorm2d(c_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = self.pad
        x = F.pad(x, (p, p, 0, 0), mode="circular")
        x = F.pad(x, (0, 0, p, p))
        return F.leaky_relu(self.norm(self.conv(x)), 0.1)


class CircularConv1d(nn.Module):
    """Conv1d over azimuth columns with circular padding, residual."""

    def __init__(self, c: int, k: int = 3):
        super().__init__()
        self.pad = k // 2
        self.conv = nn.Conv1d(c, c, k, bias=False)
        self.norm = nn.BatchNorm1d(c)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv(F.pad(x, (self.pad, self.pad), mode="circular"))
        return x + F.leaky_relu(self.norm(y), 0.1)


class RangeImageEncoder(nn.Module):
    """Range image ``(B, C, H, W)`` -> column features ``(B, D, W / 2**width_downsample)``.

    Args:
        in_channels: input channels (range, intensity, mask, ...).
        widths: channels per stage; every stage halves the height, the first
            ``width_downsample`` stages also halve the width.
        context: circular 1-D convolutions over the columns after pooling over rows.
    """

    def __init__(
        self,
        in_channels: int = 3,
        widths: tuple[int, ...] = (16, 32, 64, 64),
        width_downsample: int = 2,
        context: int = 2,
        **_: object,
    ):
        super().__init__()
        layers, c = [], in_channels
        for i, w in enumerate(widths):
            sw = 2 if i < width_downsample else 1
            layers += [CircularConv2d(c, w, 3, stride=(2, sw)), CircularConv2d(w, w, 3)]
            c = w
        self.stages = nn.Sequential(*layers)
        self.context = nn.Sequential(*[CircularConv1d(c) for _ in range(context)])
        self.out_channels = c
        self.col_factor = 2**width_downsample

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        f = self.stages(image)  # (B, D, H', W')
        f = f.amax(dim=2)  # pool over elevation
        return self.context(f)


def _knn(xyz: torch.Tensor, k: int) -> torch.Tensor:
    """Indices ``(B, N, k)`` of each point's k nearest neighbours (itself included)."""
    d = torch.cdist(xyz, xyz)
    return d.topk(k, dim=-1, largest=False).indices


def _gather(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x (B, N, C)``, ``idx (B, N, k)`` -> ``(B, N, k, C)``."""
    b, n, k = idx.shape
    flat = idx.reshape(b, n * k, 1).expand(-1, -1, x.shape[-1])
    return torch.gather(x, 1, flat).reshape(b, n, k, x.shape[-1])


class PointConv(nn.Module):
    """One point convolution: ``h_i = max_j MLP([local offset_ij, f_j])`` over the kNN graph."""

    def __init__(self, c_in: int, c_out: int):
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(c_in + 3, c_out), nn.LeakyReLU(0.1), nn.Linear(c_out, c_out)
        )
        self.norm = nn.LayerNorm(c_out)

    def forward(self, offsets: torch.Tensor, feats: torch.Tensor, idx: torch.Tensor):
        nb = _gather(feats, idx)  # (B, N, k, C)
        h = self.mlp(torch.cat([offsets, nb], dim=-1)).amax(dim=2)
        return F.leaky_relu(self.norm(h), 0.1)


class PointConvEncoder(nn.Module):
    """Points ``(B, N, 4)`` (sensor frame, N fixed by the dataset) -> ``(B, D, columns)``.

    Points with all-zero rows are padding and ignored.
    """

    def __init__(
        self,
        columns: int = 90,
        widths: tuple[int, ...] = (32, 64, 64),
        k: int = 16,
        max_range: float = 80.0,
        context: int = 2,
        **_: object,
    ):
        super().__init__()
        self.columns, self.k, self.max_range = int(columns), int(k), float(max_range)
        self.stem = nn.Linear(3, widths[0])
        convs, c = [], widths[0]
        for w in widths:
            convs.append(PointConv(c, w))
            c = w
        self.convs = nn.ModuleList(convs)
        self.context = nn.Sequential(*[CircularConv1d(c) for _ in range(context)])
        self.out_channels = c
        self.col_factor = 1

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        xyz = points[..., :3]
        valid = xyz.abs().sum(-1) > 0
        rxy = torch.linalg.norm(xyz[..., :2], dim=-1).clamp_min(1e-3)
        er = torch.stack([xyz[..., 0] / rxy, xyz[..., 1] / rxy], -1)  # radial unit (B, N, 2)
        et = torch.stack([-er[..., 1], er[..., 0]], -1)  # tangential unit
        inten = points[..., 3:4] if points.shape[-1] > 3 else torch.zeros_like(rxy)[..., None]
        f = self.stem(torch.cat([rxy[..., None] / self.max_range, xyz[..., 2:3] / 10, inten], -1))
        xyz_far = torch.where(valid[..., None], xyz, torch.full_like(xyz, 1e6))
        idx = _knn(xyz_far, self.k)
        nb = _gather(xyz, idx) - xyz[:, :, None, :]  # (B, N, k, 3)
        offsets = (
            torch.stack(
                [
                    (nb[..., :2] * er[:, :, None, :]).sum(-1),
                    (nb[..., :2] * et[:, :, None, :]).sum(-1),
                    nb[..., 2],
                ],
                -1,
            )
            / 2.0
        )
        for conv in self.convs:
            f = conv(offsets, f, idx)
        # Scatter-max per azimuth column.
        az = torch.atan2(xyz[..., 1], xyz[..., 0])
        col = ((az + math.pi) / (2 * math.pi) * self.columns).long().clamp(0, self.columns - 1)
        b, n, c = f.shape
        f = torch.where(valid[..., None], f, torch.full_like(f, -1e4))
        out = torch.full((b, self.columns, c), -1e4, dtype=f.dtype, device=f.device)
        out = out.scatter_reduce(1, col[..., None].expand(-1, -1, c), f, reduce="amax")
        out = torch.where(out < -1e3, torch.zeros_like(out), out)  # empty columns
        return self.context(out.transpose(1, 2))


def build_encoder(kind: str, **kwargs) -> nn.Module:
    """``range`` or ``point``."""
    if kind == "range":
        return RangeImageEncoder(**kwargs)
    if kind == "point":
        return PointConvEncoder(**kwargs)
    from dlc.errors import ConfigError

    raise ConfigError(f"model.encoder must be range|point, got {kind!r}")
