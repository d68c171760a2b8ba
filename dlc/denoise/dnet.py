"""D-Net inference wrapper behind the :class:`~dlc.denoise.base.Denoiser` interface."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import torch

from dlc.checkpoint import (
    INTENSITY_UNIT,
    check_model_name,
    intensity_convention,
    load_checkpoint,
    load_network_weights,
)
from dlc.denoise.base import Denoiser
from dlc.device import resolve_device, resolve_precision
from dlc.errors import ConfigError, DataError
from dlc.geometry.voxel import voxel_representatives
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig

#: ``denoiser.runtime`` options
RUNTIMES = ("auto", "torch", "onnxruntime")


class DNetDenoiser(Denoiser):
    """Runs :class:`DenoiseNet` on a cloud: points with ``logit > threshold`` are removed,
    the rest are moved by the predicted displacement (``move=False`` keeps them in place).

    Intensities: the network was trained on ``[0, 1]`` (the checkpoint's ``intensity: unit``,
    assumed for checkpoints without the record; another convention is refused), what dlc's
    readers give. A model that reads intensity (``intensity_feature``) warns once when a cloud
    has values outside ``[0, 1]`` (data of another convention: the sensor's ``intensity_scale``
    is not set right).

    Args:
        checkpoint: a training (``last/best.ckpt``) or exported (``denoise_net.pt``) checkpoint,
            loaded and checked here, when the denoiser is built (content hash, finite weights
            and threshold: :func:`dlc.checkpoint.load_checkpoint`).
        model: an already built model instead of a checkpoint.
        threshold: outlier-logit threshold; None: the checkpoint's calibrated ``threshold``
            (max F1 on the validation patches, or for a distilled D-Net the teacher's removal
            share on the validation maps; :func:`dlc.train.export.export_dnet`), else 0.
        operating_point: with ``threshold`` None, one of the checkpoint's
            ``operating_points`` instead: the threshold chosen on one training source's
            validation maps alone (e.g. ``synthetic_pipeline``: the simulator's default noise
            on a 10 Hz HDL-64); None: ``threshold`` (chosen on all of them).
        chunk: query points per forward chunk.
        precision: ``fp32``, ``bf16`` (autocast) or ``auto`` (bf16 where the hardware has it,
            :func:`dlc.device.resolve_precision`).
        seed: neighbour-sampling seed (inference is deterministic for a given seed).
        threads: torch CPU threads (None: leave as is).
        device: ``auto`` (a GPU when torch sees one), ``cpu`` or ``cuda``.
        runtime: the network's runtime: ``torch`` (eager), ``onnxruntime``
            (:mod:`dlc.denoise.onnx_runtime`, CPU, fp32) or ``auto``: ONNX Runtime on a CPU in
            fp32, eager torch on a GPU or in bf16.
        voxel_m: the point density the network sees (m): a cloud with several points in one
            voxel of this size (a raw scan, a dense solid-state cloud) goes to the network as
            the first point of every voxel, and every point takes its voxel's decision and
            displacement; a cloud already thinned at it (the pipeline's local maps) is run as
            it is. ``"checkpoint"``: the training maps' voxel (the run's ``data.voxel_m``;
            none recorded: as given); None: every cloud as given.
    """

    name = "dnet"

    def __init__(self, checkpoint: str | Path | None = None, model: DenoiseNet | None = None,
                 threshold: float | None = None, move: bool = True, chunk: int = 1024,
                 precision: str = "fp32", seed: int = 0, threads: int | None = None,
                 device: str = "cpu", backend: str | None = None,
                 runtime: str = "torch", voxel_m: float | str | None = None,
                 operating_point: str | None = None):  # fmt: skip
        stored_threshold = 0.0
        self.intensity = INTENSITY_UNIT
        ckpt = {}
        if model is None:
            if checkpoint is None:
                raise ValueError("DNetDenoiser needs a checkpoint or a model")
            ckpt = load_checkpoint(checkpoint)
            check_model_name(ckpt, "DenoiseNet", checkpoint)
            self.intensity = intensity_convention(ckpt, checkpoint)
            stored_threshold = float(ckpt.get("threshold", 0.0))
            cfg = ckpt.get("model_config")
            if cfg is None:
                raise DataError(checkpoint, "checkpoint has no model_config")
            try:
                model = DenoiseNet(DenoiseNetConfig.from_any(cfg))
            except TypeError as exc:
                raise DataError(
                    checkpoint, f"model_config does not fit DenoiseNet ({exc})"
                ) from exc
            load_network_weights(model, ckpt, checkpoint)
        if backend is not None:  # neighbour search at inference (same distribution of draws)
            from dlc.geometry.neighbors import default_backend

            model.cfg.backend = default_backend() if backend == "auto" else backend
        self.device = resolve_device(device)
        self.model = model.to(self.device).eval()
        self.operating_points = {str(k): float(v) for k, v in
                                 (ckpt.get("operating_points") or {}).items()}  # fmt: skip
        if threshold is None and operating_point is not None:
            threshold = self._operating_point(str(operating_point), checkpoint)
        self.threshold = stored_threshold if threshold is None else float(threshold)
        if np.isnan(self.threshold):  # every logit <= NaN is False: every point removed
            if threshold is not None:
                raise ConfigError("denoiser.threshold=nan: give a number, or null (calibrated)")
            raise DataError(checkpoint, "stored threshold is NaN: set denoiser.threshold")
        self.move, self.chunk = bool(move), int(chunk)
        self.dtype = resolve_precision(precision, self.device)
        self.runtime = self._runtime(runtime)
        self._onnx = None
        if self.runtime == "onnxruntime":
            from dlc.denoise.onnx_runtime import OnnxDenoiseNet

            self._onnx = OnnxDenoiseNet(self.model, threads)
        self.voxel_m = input_voxel(voxel_m, ckpt)
        self.seed = seed
        self.source = checkpoint or "the given model"
        self._warned = False
        if threads:
            torch.set_num_threads(int(threads))

    def _operating_point(self, name: str, checkpoint) -> float:
        """The threshold of operating point ``name``, or a ConfigError naming the ones there are."""
        if name not in self.operating_points:
            have = ", ".join(sorted(self.operating_points)) or "none, only its one threshold"
            raise ConfigError(
                f"denoiser.operating_point={name}: {checkpoint or 'the model'} has {have}"
            )
        return self.operating_points[name]

    def _runtime(self, runtime: str) -> str:
        """``runtime`` resolved against the device and precision (see the class docs)."""
        if runtime not in RUNTIMES:
            raise ConfigError(f"denoiser.runtime={runtime!r}: use one of {', '.join(RUNTIMES)}")
        eager_only = self.device.type != "cpu" or self.dtype != torch.float32
        if runtime == "auto":
            return "torch" if eager_only else "onnxruntime"
        if runtime == "onnxruntime" and eager_only:
            raise ConfigError(
                f"denoiser.runtime=onnxruntime runs fp32 on the CPU; with device={self.device.type}"
                " or precision=bf16 use denoiser.runtime=torch (or auto)"
            )
        return runtime

    def _check_intensity(self, points: np.ndarray) -> None:
        """Warn once when an intensity-reading model gets intensities outside ``[0, 1]``."""
        if self._warned or not self.model.cfg.intensity_feature or points.shape[1] < 4:
            return
        lo, hi = float(points[:, 3].min()), float(points[:, 3].max())
        if lo < 0.0 or hi > 1.0:
            self._warned = True
            warnings.warn(
                f"dnet: intensities span [{lo:.3g}, {hi:.3g}], but {self.source} was trained on"
                " 0-1 ones (intensity: unit, dlc.io.intensity) and reads them: its outlier"
                " scores do not hold on data of another convention. Set the sensor's raw scale,"
                " sensor.intensity_scale=255 (or 65535), or dataset.intensity_scale",
                stacklevel=3,
            )

    def network(self, points: np.ndarray, neighbors: tuple) -> dict[str, np.ndarray]:
        """The network's outputs (:meth:`DenoiseNet.predict`'s) for a cloud and its sampled
        ``neighbors``, in this denoiser's runtime, precision and chunking."""
        if self._onnx is not None:
            return self._onnx.predict(points, neighbors, chunk=self.chunk)
        return self.model.predict(points, chunk=self.chunk, dtype=self.dtype, neighbors=neighbors)

    def filter(self, points):
        n = len(points)
        if n == 0:
            return np.zeros(0, dtype=bool), None, None
        self._check_intensity(points)
        if self.voxel_m is not None:
            reps, owner = voxel_representatives(points, self.voxel_m)
            if len(reps) < n:  # denser than the network's input: decide per voxel
                keep, moved, logit = self._decide(points[reps])
                if moved is not None:
                    moved = points[:, :3] + (moved - points[reps, :3])[owner]
                return keep[owner], moved, logit[owner]
        return self._decide(points)

    def _decide(self, points: np.ndarray) -> tuple:
        """Keep mask, moved xyz (None without ``move``) and logits of the network on ``points``."""
        out = self.network(points, self.model.sample_neighbors(points[:, :3], self.seed))
        keep = out["logit"] <= self.threshold
        moved = out["points"] if self.move else None
        return keep, moved, out["logit"]


def input_voxel(voxel_m: float | str | None, ckpt: dict) -> float | None:
    """``DNetDenoiser(voxel_m=...)`` resolved: a size in metres, or None (clouds as given)."""
    if voxel_m == "checkpoint":
        voxel_m = ((ckpt.get("config") or {}).get("data") or {}).get("voxel_m")
    if voxel_m is None:
        return None
    try:
        size = float(voxel_m)
    except (TypeError, ValueError):
        size = float("nan")
    if not size > 0:
        raise ConfigError(
            f"denoiser.voxel_m={voxel_m!r}: give a size in metres, 'checkpoint' or null"
        )
    return size
