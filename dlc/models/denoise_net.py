"""Denoise-Net (D-Net): per-point displacement, normal and outlier logit for a local map.

For every query point ``p`` two neighbour sets are sampled at random (``k_small`` inside
``r_small``, ``k_large`` inside ``r_large``, padded by repetition; see
:mod:`dlc.geometry.neighbors`). One shared-weight-per-scale MLP (widths ``16 -> 64 -> 256``)
embeds every neighbour ``q`` from its relative coordinates ``(q - p) / r`` plus two inputs
beyond the paper (the component of ``q - p`` along the sensor ray through ``p``, and the
neighbour's intensity), and max-pools over the neighbours -> ``N x 2 x 256``. An LSTM runs over
the two scales; an MLP head on its last hidden state (plus the point's range and intensity, and
optionally its line-of-sight gap: ``visibility_feature``, :mod:`dlc.geometry.visibility`)
outputs a displacement (bounded by ``max_disp``, metres), a unit normal and an outlier logit.

Efficiency: the first linear layer is applied once per *point* (``W1 q``) and the pair term is
``W1 q - W1 p`` (exact, no ``(N, k, 3)`` tensor); the last layer's bias and ReLU are applied
after the max-pool (exact, ReLU is monotone), so the largest tensor only sees one matmul and
one max. Inference runs over query chunks (:meth:`DenoiseNet.predict`).

Coordinates are metres in the local-map (keyframe sensor) frame, sensor at the origin.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn

from dlc.geometry.neighbors import DEFAULT_MAX_CANDIDATES, build
from dlc.geometry.visibility import occlusion_gap


@dataclass
class DenoiseNetConfig:
    """Hyper-parameters (``configs/train/denoise/model/*.yaml``; stored in checkpoints)."""

    k_small: int = 16
    k_large: int = 16
    r_small: float = 0.3  # metres
    r_large: float = 1.0  # metres
    widths: list[int] = field(default_factory=lambda: [16, 64, 256])
    lstm_hidden: int = 128
    head: list[int] = field(default_factory=lambda: [128, 64])
    max_disp: float = 0.1  # metres
    ray_feature: bool = True  # (q - p) . ray direction as an extra neighbour input
    intensity_feature: bool = True
    count_feature: bool = True  # log #points inside each ball (capped) as a head input
    range_scale: float = 50.0  # metres; the head sees range / range_scale
    # the point's line-of-sight gap (dlc.geometry.visibility.occlusion_gap over the whole cloud,
    # from the frame's origin: the sensor) as a head input: returns behind glass
    visibility_feature: bool = False
    visibility_azimuth_deg: float = 1.0
    visibility_elevation_deg: float = 0.5
    max_candidates: int = DEFAULT_MAX_CANDIDATES
    backend: str = "kdtree"

    @classmethod
    def from_any(cls, cfg) -> DenoiseNetConfig:
        if isinstance(cfg, cls):
            return cfg
        data = dict(cfg or {})
        data.pop("_target_", None)
        data.pop("name", None)
        for k in ("widths", "head"):
            if k in data:
                data[k] = [int(x) for x in data[k]]
        return cls(**data)


def point_visibility(cfg: DenoiseNetConfig, xyz: np.ndarray) -> np.ndarray | None:
    """D-Net's ``visibility`` input for a whole cloud ``(N, 3)`` (metres, sensor / keyframe
    frame): ``float32 (N,)`` occlusion gaps at ``cfg``'s bin sizes, None without
    ``cfg.visibility_feature``. Training computes it on the whole local map a patch is cut from,
    inference on the whole cloud, so both see the same values."""
    if not cfg.visibility_feature:
        return None
    return occlusion_gap(xyz, cfg.visibility_azimuth_deg, cfg.visibility_elevation_deg)


class ScaleEncoder(nn.Module):
    """PointNet-style MLP over the neighbours of one scale, max-pooled (see module docs)."""

    def __init__(self, widths: list[int], in_extra: int, ray_feature: bool):
        super().__init__()
        if len(widths) < 2:
            raise ValueError(f"need at least two MLP widths, got {widths}")
        self.first = nn.Linear(3 + in_extra, widths[0])  # columns: xyz, [intensity]
        self.ray = nn.Parameter(torch.zeros(widths[0])) if ray_feature else None
        self.mid = nn.ModuleList(
            nn.Linear(a, b) for a, b in zip(widths[:-2], widths[1:-1], strict=True)
        )
        self.last = nn.Linear(widths[-2], widths[-1])
        self.out_dim = widths[-1]

    def point_projection(self, xyz_r: torch.Tensor, extra: torch.Tensor | None) -> torch.Tensor:
        """``W1 [x/r, extra]`` for every point: ``(C, w0)``; xyz_r is already divided by r."""
        w = self.first.weight
        proj = xyz_r @ w[:, :3].T
        if extra is not None:
            proj = proj + extra @ w[:, 3:].T
        return proj

    def forward(
        self,
        proj: torch.Tensor,
        xyz_r: torch.Tensor,
        query: torch.Tensor,
        nbr: torch.Tensor,
        ray_dir: torch.Tensor | None,
    ) -> torch.Tensor:
        """Features ``(Q, out_dim)`` of queries ``(Q,)`` with neighbour indices ``(Q, k)``."""
        w3 = self.first.weight[:, :3]
        p_r = xyz_r[query]
        # per query, everything of the pair term that does not depend on the neighbour:
        # W1 p / r - b (intensity of p itself is not a pair input) [+ (p / r . ray) w_ray]
        centre = p_r @ w3.T - self.first.bias
        h = proj[nbr]
        if self.ray is not None and ray_dir is not None:
            centre = centre + (p_r * ray_dir).sum(1, keepdim=True) * self.ray
            along = torch.einsum("qki,qi->qk", xyz_r[nbr], ray_dir)  # q / r . ray
            h = h + along[..., None] * self.ray
        h = h - centre[:, None, :]
        h = torch.relu(h)
        for layer in self.mid:
            h = torch.relu(layer(h))
        y = h @ self.last.weight.T  # (Q, k, out)
        return torch.relu(y.amax(dim=1) + self.last.bias)


class DenoiseNet(nn.Module):
    """D-Net; see the module docstring. ``forward`` works on flat index sets (batched by the
    caller via index offsets), :meth:`predict` on a whole cloud in chunks."""

    def __init__(self, cfg: DenoiseNetConfig | dict | None = None, **kwargs):
        super().__init__()
        cfg = DenoiseNetConfig.from_any(
            {**(asdict(cfg) if isinstance(cfg, DenoiseNetConfig) else dict(cfg or {})), **kwargs}
        )
        self.cfg = cfg
        extra = 1 if cfg.intensity_feature else 0
        self.enc_small = ScaleEncoder(cfg.widths, extra, cfg.ray_feature)
        self.enc_large = ScaleEncoder(cfg.widths, extra, cfg.ray_feature)
        self.lstm = nn.LSTM(cfg.widths[-1], cfg.lstm_hidden, batch_first=True)
        layers: list[nn.Module] = []
        prev = self._head_inputs()
        for w in cfg.head:
            layers += [nn.Linear(prev, w), nn.ReLU()]
            prev = w
        layers.append(nn.Linear(prev, 7))
        self.head = nn.Sequential(*layers)
        with torch.no_grad():  # start as the identity: zero displacement
            layers[-1].weight[:3].zero_()
            layers[-1].bias[:3].zero_()

    def config_dict(self) -> dict:
        return asdict(self.cfg)

    def _head_inputs(self) -> int:
        """Width of the head's input: LSTM state, range [, intensity] [, counts] [, gap]."""
        c = self.cfg
        return (c.lstm_hidden + 1 + (1 if c.intensity_feature else 0)
                + (2 if c.count_feature else 0) + (1 if c.visibility_feature else 0))  # fmt: skip

    # -- core
    def forward(
        self,
        xyz: torch.Tensor,
        intensity: torch.Tensor | None,
        query: torch.Tensor,
        nbr_small: torch.Tensor,
        nbr_large: torch.Tensor,
        counts: torch.Tensor | None = None,
        visibility: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """Predictions for ``query`` ``(Q,)`` indices of a flat cloud ``xyz`` ``(C, 3)``.

        ``intensity`` ``(C,)`` in [0, 1] (ignored unless ``intensity_feature``); neighbour
        indices ``(Q, k)`` point into the same cloud; ``counts`` ``(Q, 2)`` points inside the
        two balls (required with ``count_feature``); ``visibility`` ``(C,)`` the cloud's
        occlusion gaps (required with ``visibility_feature``: :func:`point_visibility` of the
        whole cloud the patch was cut from). Returns ``disp`` ``(Q, 3)`` metres,
        ``normal`` ``(Q, 3)`` unit, ``logit`` ``(Q,)`` (> 0: outlier), ``points`` = query + disp.
        """
        c = self.cfg
        extra = intensity[:, None].to(xyz.dtype) if c.intensity_feature else None
        p = xyz[query]
        rng = torch.linalg.norm(p, dim=1, keepdim=True)
        ray_dir = p / rng.clamp_min(1e-6) if c.ray_feature else None
        feats = []
        for enc, r, nbr in (
            (self.enc_small, c.r_small, nbr_small),
            (self.enc_large, c.r_large, nbr_large),
        ):
            xyz_r = xyz / r
            proj = enc.point_projection(xyz_r, extra)
            feats.append(enc(proj, xyz_r, query, nbr, ray_dir))
        seq = torch.stack(feats, dim=1)  # (Q, 2, 256): small scale first
        with torch.autocast(seq.device.type, enabled=False):  # no bf16 LSTM kernel on CPU
            _, (h, _) = self.lstm(seq.float())
        head_in = [h[-1], rng / c.range_scale]
        if extra is not None:
            head_in.append(extra[query])
        if c.count_feature:
            if counts is None:
                raise ValueError("count_feature needs the neighbour counts (Q, 2)")
            norm = float(np.log1p(c.max_candidates))
            head_in.append(torch.log1p(counts.to(p.dtype)) / norm)
        if c.visibility_feature:
            if visibility is None:
                raise ValueError("visibility_feature needs the cloud's occlusion gaps (C,)")
            head_in.append(visibility[query][:, None].to(p.dtype))
        out = self.head(torch.cat(head_in, dim=1)).float()
        disp = torch.tanh(out[:, :3]) * c.max_disp
        normal = nn.functional.normalize(out[:, 3:6], dim=1, eps=1e-6)
        return {"disp": disp, "normal": normal, "logit": out[:, 6], "points": p + disp}

    # -- inference on whole clouds
    def sample_neighbors(
        self, xyz: np.ndarray, rng: np.random.Generator | int | None = 0, index=None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Two-scale random neighbour indices ``(N, k_small)``, ``(N, k_large)`` of a cloud
        and the capped point counts inside both balls ``(N, 2)``."""
        c = self.cfg
        index = index if index is not None else build(xyz, c.backend)
        (small, large), counts = index.sample_two_radii(
            xyz,
            (c.r_small, c.r_large),
            (c.k_small, c.k_large),
            rng,
            c.max_candidates,
            return_counts=True,
        )
        return small, large, counts

    @torch.no_grad()
    def predict(
        self,
        points: np.ndarray,
        chunk: int = 4096,
        seed: int = 0,
        dtype: torch.dtype = torch.float32,
        neighbors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> dict[str, np.ndarray]:
        """Run on a ``(N, 3|4)`` cloud (x, y, z metres in the sensor/keyframe frame [, intensity])
        in chunks of ``chunk`` query points. Returns numpy ``points`` ``(N, 3)`` (denoised),
        ``disp``, ``normal``, ``logit`` ``(N,)``. ``dtype=torch.bfloat16`` runs under autocast.
        """
        pts = np.asarray(points, dtype=np.float32)
        n = len(pts)
        if n == 0:
            z = np.zeros((0, 3), np.float32)
            return {"points": z, "disp": z, "normal": z, "logit": np.zeros(0, np.float32)}
        was_training = self.training
        self.eval()
        device = next(self.parameters()).device
        nb = neighbors if neighbors is not None else self.sample_neighbors(pts[:, :3], seed)
        small, large, counts = nb
        xyz = torch.from_numpy(np.ascontiguousarray(pts[:, :3])).to(device)
        inten = torch.from_numpy(
            pts[:, 3].copy() if pts.shape[1] > 3 else np.zeros(n, np.float32)
        ).to(device)
        ns, nl = torch.from_numpy(small).to(device), torch.from_numpy(large).to(device)
        cnt = torch.from_numpy(counts).to(device)
        vis = point_visibility(self.cfg, pts[:, :3])
        vis = None if vis is None else torch.from_numpy(vis).to(device)
        outs: dict[str, list[torch.Tensor]] = {"points": [], "disp": [], "normal": [], "logit": []}
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=dtype == torch.bfloat16):
            for s in range(0, n, chunk):
                q = torch.arange(s, min(s + chunk, n), device=device)
                o = self(xyz, inten, q, ns[s : s + chunk], nl[s : s + chunk], cnt[s : s + chunk],
                         vis)  # fmt: skip
                for k in outs:
                    outs[k].append(o[k].float())
        self.train(was_training)
        return {k: torch.cat(v).cpu().numpy() for k, v in outs.items()}

    def flops_per_point(self) -> int:
        """Multiply-adds x 2 of one point's forward pass (matmuls only)."""
        c = self.cfg
        w = c.widths
        pair = 3 * w[0] + (1 if c.ray_feature else 0) * w[0]
        pair += sum(a * b for a, b in zip(w[:-1], w[1:], strict=True))
        enc = (c.k_small + c.k_large) * pair
        point_proj = 2 * (3 + (1 if c.intensity_feature else 0)) * w[0] * 2  # two scales, W1 p
        h = c.lstm_hidden
        lstm = 2 * 4 * h * (w[-1] + h)
        dims = [self._head_inputs(), *c.head, 7]
        head = sum(a * b for a, b in zip(dims[:-1], dims[1:], strict=True))
        return 2 * (enc + point_proj + lstm + head)
