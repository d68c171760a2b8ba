"""``loop=lcnet``: the LC-Net detector.

Per keyframe the encoder runs once; its yaw-invariant descriptor goes into a kNN index
(:class:`dlc.loop.index.GrowingIndex`, a kd-tree, so a query does not scan the database) and
its column features are kept. A query takes the ``num_candidates`` nearest descriptors
among the searchable entries (old enough in time and distance travelled, see
:mod:`dlc.loop.base`) and re-ranks them with the pair head: score = overlap
probability, yaw = the head's circular soft-argmax (candidate heading in the query frame).

Projection: ``projection=sensor`` (default) projects with the current sensor's vertical field
of view into the checkpoint's ``rows x cols`` grid, so a network trained on one sensor runs on
another; ``projection=checkpoint`` uses the training grid as is. Asking for another image size
than the checkpoint's (``rows``/``cols``) is refused with a clear error.

Trailing context (:mod:`dlc.loop.context`): ``context_m=auto`` describes keyframes as the
checkpoint was trained (its ``model_config["context_m"]``, itself ``auto`` or metres; a
checkpoint without it was trained on keyframes alone); a number overrides it. A sensor with a
narrow horizontal field of view gets ``narrow_fov_checkpoint`` when one is set (the shipped
``checkpoints/lc_net_narrow.pt``, trained with ``auto``: 40 m of trailing keyframes).

Refinement (``refine``, on by default): the top candidate moves to the database keyframe where
registering the query to it puts the query, its score weighted down when that alignment is not
distinctive (:mod:`dlc.loop.refine`).

In the SLAM loop (``within``: the keyframes the drift gate lets through) every allowed entry is
re-ranked by the pair head, up to :data:`WITHIN_CANDIDATES` (the nearest descriptors first),
instead of the descriptor shortlist; the loop closer verifies the best ``top_k`` (3).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dlc.checkpoint import check_model_name, load_checkpoint, load_network_weights
from dlc.device import resolve_device
from dlc.errors import ConfigError, DataError
from dlc.loop.base import (
    HEADING_TOLERANCE_DEG,
    MIN_TIME_GAP_S,
    MIN_TRAVELLED_M,
    LoopCandidate,
    LoopDetector,
)
from dlc.loop.context import is_narrow_fov, resolve_context_m
from dlc.loop.index import GrowingIndex
from dlc.loop.preprocess import Preprocessor, network_projection
from dlc.loop.range_image import RangeProjection
from dlc.models.lc_net import LCNet, LCNetConfig

#: a query given the keyframes it may match (``within``: the SLAM loop's drift gate) re-ranks
#: at most this many of them with the pair head, the nearest descriptors first
WITHIN_CANDIDATES = 50


def load_lcnet(path: str | Path) -> tuple[LCNet, RangeProjection, dict]:
    """Model (eval mode), its training projection (with the pixel rule the model records) and
    the checkpoint dict.

    Accepts the shipped weights and training checkpoints (``best.ckpt``, whose state dict is
    the task's: see :func:`dlc.checkpoint.network_state`)."""
    ckpt = load_checkpoint(path)
    check_model_name(ckpt, "lc_net", path)
    mc = dict(ckpt.get("model_config") or {})
    proj = mc.pop("projection", None)
    if proj is None:
        raise DataError(path, "LC-Net checkpoint has no projection in its model_config")
    fields = LCNetConfig.__dataclass_fields__
    model = LCNet(LCNetConfig(**{k: v for k, v in mc.items() if k in fields}))
    load_network_weights(model, ckpt, path)
    model.eval()
    return model, replace(RangeProjection(**proj), pixel_return=model.cfg.pixel_return), ckpt


def trained_context(ckpt: Mapping[str, Any]) -> float | str:
    """The trailing-context setting an LC-Net checkpoint was trained with (metres or
    ``auto``; 0 for checkpoints from before it existed)."""
    return (ckpt.get("model_config") or {}).get("context_m", 0.0)


def _loaded(path: str | Path) -> tuple[LCNet, RangeProjection, float | str, str | Path]:
    """``(model, training projection, trained context setting, path)`` of a checkpoint."""
    model, projection, ckpt = load_lcnet(path)
    return model, projection, trained_context(ckpt), path


class LCNetDetector(LoopDetector):
    """See the module docstring."""

    name = "lcnet"
    searches_within = True

    def __init__(
        self,
        checkpoint: str | Path = "checkpoints/lc_net.pt",
        sensor: Mapping[str, Any] | str | None = None,
        projection: str = "sensor",
        rows: int | None = None,
        cols: int | None = None,
        num_candidates: int = 10,
        min_time_gap_s: float = MIN_TIME_GAP_S,
        min_travelled_m: float = MIN_TRAVELLED_M,
        min_points: int = 100,
        top_k: int = 3,
        threads: int | None = None,
        model: LCNet | None = None,
        train_projection: RangeProjection | None = None,
        device: str = "auto",
        context_m: float | str = "auto",
        trained_context_m: float | str = 0.0,
        narrow_fov_checkpoint: str | Path | None = None,
        refine: bool | str | Mapping[str, Any] = True,
        heading_tolerance_deg: float | None = HEADING_TOLERANCE_DEG,
        start_alone: bool = False,
    ):
        """``narrow_fov_checkpoint``: the weights for a narrow horizontal field of view
        (:func:`dlc.loop.context.is_narrow_fov`: the sensor's ``fov_h_deg``, else the first
        keyframe's azimuth coverage); None: ``checkpoint`` for every sensor.
        ``trained_context_m``: the context setting of a ``model`` passed in (a loaded
        checkpoint brings its own)."""
        if projection not in ("sensor", "checkpoint"):
            raise ConfigError(f"loop.projection must be sensor|checkpoint, got {projection!r}")
        if threads:
            torch.set_num_threads(int(threads))
        self.device = resolve_device(device)  # auto: a GPU when torch sees one
        self._asked_size = (rows, cols)
        self._asked_context = context_m
        self._projection_mode = projection
        self._pre: Preprocessor | None = None
        self.num_candidates = int(num_candidates)
        self._db = _Descriptors()  # every entry, described with its context
        self._start_db = _Descriptors()  # start_alone: the first entries, described alone
        self.model: LCNet | None = None
        self.checkpoint: Path | None = None
        narrow = is_narrow_fov(sensor)
        #: both loaded (a damaged file fails here) when the field of view is not known yet
        self._pending: dict[bool, tuple] | None = None
        if model is not None:
            self._use(model, train_projection, trained_context_m, checkpoint)
        elif narrow_fov_checkpoint is None or narrow is not None:
            self._use(*_loaded(narrow_fov_checkpoint if narrow and narrow_fov_checkpoint
                               else checkpoint))  # fmt: skip
        else:
            self._pending = {False: _loaded(checkpoint), True: _loaded(narrow_fov_checkpoint)}
        # without a model yet the context is decided with it, on the first keyframe
        setting = self._context_setting() if self.model is not None else None
        super().__init__(min_time_gap_s=min_time_gap_s, min_travelled_m=min_travelled_m,
                         min_points=min_points, top_k=top_k, sensor=sensor,
                         context_m=setting, refine=refine,
                         heading_tolerance_deg=heading_tolerance_deg,
                         start_alone=start_alone)  # fmt: skip
        if self.model is None:
            self.context_m = None

    def _context_setting(self) -> float | str:
        return self._trained_context if self._asked_context == "auto" else self._asked_context

    def _use(self, model: LCNet, projection: RangeProjection | None, trained: float | str,
             path: str | Path) -> None:  # fmt: skip
        self.model = model.eval().to(self.device)
        self.cfg = model.cfg
        self.checkpoint = Path(path)
        self._train_projection = projection
        self._trained_context = trained
        rows, cols = self._asked_size
        if (rows is not None and rows != self.cfg.rows) or (
            cols is not None and cols != self.cfg.cols
        ):
            raise DataError(
                path,
                f"checkpoint was trained for a {self.cfg.rows}x{self.cfg.cols} range image, "
                f"the config asks for {rows or self.cfg.rows}x{cols or self.cfg.cols}",
            )
        self._db.open(self.cfg.descriptor_dim)
        self._start_db.open(self.cfg.descriptor_dim)

    def _ensure_model(self, points: np.ndarray) -> None:
        """Take the checkpoint for this field of view, decided on ``points``."""
        if self.model is None:
            self._use(*self._pending[bool(is_narrow_fov(self.sensor, points))])
            self._pending = None

    def _decide_context(self, points: np.ndarray) -> float:
        self._ensure_model(points)
        return float(resolve_context_m(self._context_setting(), self.sensor, points))

    def _preprocessor(self, points: np.ndarray) -> Preprocessor:
        self._ensure_model(points)
        if self._pre is None:
            if self._projection_mode == "checkpoint" or self.sensor is None:
                proj = self._train_projection
            else:
                proj = network_projection(self.sensor, self.cfg, sample_points=points)
            if self.cfg.encoder == "range":
                proj.check_fits(points, min_fraction=0.5, name=f"<{self.name} keyframe>")
            self._pre = Preprocessor(self.cfg, proj)
        return self._pre

    @torch.no_grad()
    def encode(self, points: np.ndarray) -> tuple[torch.Tensor, np.ndarray]:
        """Column features ``(D, W)`` and descriptor ``(descriptor_dim,)`` of one cloud."""
        x = torch.from_numpy(self._preprocessor(points)(points))[None].to(self.device)
        f, g = self.model.encode(x)
        return f[0], g[0].cpu().numpy()

    def _add(self, kf_id: int, points: np.ndarray) -> None:
        self._db.add(*self.encode(points))

    def _add_empty(self, kf_id: int) -> None:
        self._db.add_empty()

    def _add_start(self, kf_id: int, points: np.ndarray | None) -> None:
        if points is None:
            self._start_db.add_empty()
        else:
            self._start_db.add(*self.encode(points))

    def _query(
        self, kf_id: int, points: np.ndarray, k: int, n_searchable: int,
        within: np.ndarray | None = None,
    ) -> list[LoopCandidate]:  # fmt: skip
        return self._match(self._db, points, k, n_searchable, within)

    def _query_start(
        self, kf_id: int, points: np.ndarray, k: int, n_start: int,
        within: np.ndarray | None = None,
    ) -> list[LoopCandidate]:  # fmt: skip
        return self._match(self._start_db, points, k, n_start, within)

    @torch.no_grad()
    def _match(
        self, db: _Descriptors, points: np.ndarray, k: int, n_searchable: int,
        within: np.ndarray | None = None,
    ) -> list[LoopCandidate]:  # fmt: skip
        """The descriptor shortlist of ``points`` among the first ``n_searchable`` entries of
        ``db`` (``within``: among those positions, every one re-ranked up to
        :data:`WITHIN_CANDIDATES`), re-ranked by the pair head."""
        f, g = self.encode(points)
        if within is None:
            idx, _ = db.index.search(g, max(self.num_candidates, k), n_searchable)
        else:
            idx = within[within < n_searchable]
            if len(idx) > WITHIN_CANDIDATES:  # the nearest descriptors among them
                dist = np.linalg.norm(db.index.vectors()[idx] - g[None], axis=1)
                idx = idx[np.argsort(dist)[:WITHIN_CANDIDATES]]
        idx = [int(i) for i in idx if db.feats[i] is not None]
        if not idx:
            return []
        fc = torch.stack([db.feats[i].float() for i in idx])
        gc = torch.from_numpy(db.index.vectors()[idx].copy()).to(self.device)
        n = len(idx)
        gq = torch.from_numpy(g).to(self.device)[None].expand(n, -1)
        out = self.model.pair(f[None].expand(n, -1, -1), gq, fc, gc)
        score = torch.sigmoid(out["overlap_logit"]).cpu().numpy()
        yaw = out["yaw"].cpu().numpy()
        return [
            LoopCandidate(self.ids[i], float(s), float(y))
            for i, s, y in zip(idx, score, yaw, strict=True)
        ]


class _Descriptors:
    """Database entries in order: column features (None: no descriptor) and a kNN index of
    the descriptors, opened once the model (and so the descriptor size) is known."""

    def __init__(self):
        self.feats: list[torch.Tensor | None] = []
        self.index: GrowingIndex | None = None
        self._dim = 0

    def open(self, dim: int) -> None:
        """The index, with a far-away placeholder for entries added before the model."""
        self._dim = int(dim)
        self.index = GrowingIndex(self._dim)
        for _ in self.feats:
            self.index.add(self._placeholder())

    def _placeholder(self) -> np.ndarray:
        return np.full(self._dim, 1e3, dtype=np.float32)

    def add(self, feats: torch.Tensor, descriptor: np.ndarray) -> None:
        self.feats.append(feats.half())
        self.index.add(descriptor)

    def add_empty(self) -> None:
        self.feats.append(None)
        if self.index is not None:  # else open() adds its placeholder
            self.index.add(self._placeholder())
