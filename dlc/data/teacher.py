"""Distillation targets: a trained D-Net's outlier logits on every training local map.

The teacher (e.g. the paper-size ``checkpoints/denoise_net.pt``) runs once per whole local map,
as it runs in the pipeline (whole-map neighbourhoods, its own neighbour counts), and its
per-point logits are cached beside the maps under ``<cache_dir>/teacher_<hash>/<map key>.npy``,
keyed by the checkpoint's content hash and sampling seed. A patch then carries the teacher's
logit of each query point (``teacher_logit``), which :func:`dlc.losses.denoise.distill_loss`
turns into soft targets for a smaller student (``model=dnet_lite``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from dlc.errors import ConfigError


class TeacherLogits:
    """Per-point outlier logits of a D-Net checkpoint on local maps, computed once and cached.

    Args:
        checkpoint: a D-Net training or exported checkpoint.
        cache_dir: the local-map cache folder; logits go to a subfolder named by the
            checkpoint's content hash.
        seed: the teacher's neighbour-sampling seed.
        chunk: query points per teacher forward chunk.
    """

    def __init__(self, checkpoint: str | Path, cache_dir: str | Path, seed: int = 0,
                 chunk: int = 4096):  # fmt: skip
        path = Path(checkpoint)
        if not path.is_file():
            raise ConfigError(
                f"data.teacher={checkpoint}: no such checkpoint (the D-Net to distil)"
            )
        self.checkpoint = path
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        self.folder = Path(cache_dir) / f"teacher_{digest}_s{int(seed)}"
        self.seed, self.chunk = int(seed), int(chunk)
        self._model = None
        self._mem: dict[str, np.ndarray] = {}

    def __getstate__(self) -> dict:  # data-loader workers load the model themselves
        return {**self.__dict__, "_model": None, "_mem": {}}

    def _net(self):
        if self._model is None:
            from dlc.denoise.dnet import DNetDenoiser

            self._model = DNetDenoiser(self.checkpoint, seed=self.seed, chunk=self.chunk).model
        return self._model

    def logits(self, key: str, points: np.ndarray) -> np.ndarray:
        """``(N,)`` float32 teacher logits of the local map ``key`` with ``points`` ``(N, 4)``
        (x, y, z metres in the keyframe frame, intensity in [0, 1])."""
        if key in self._mem:
            return self._mem[key]
        path = self.folder / f"{key}.npy"
        out = np.load(path) if path.is_file() else None
        if out is None or len(out) != len(points):
            out = self._net().predict(points, chunk=self.chunk, seed=self.seed)["logit"]
            out = out.astype(np.float32)
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(path.name + ".tmp.npy")
            np.save(tmp, out)
            tmp.replace(path)
        self._mem[key] = out
        return out
