"""D-Net's network under ONNX Runtime (``denoiser.runtime=onnxruntime``).

The trained :class:`~dlc.models.denoise_net.DenoiseNet` is exported once, in memory, when the
denoiser is built (about a second) and run by ONNX Runtime's CPU kernels; neighbour sampling
stays dlc's (:meth:`DenoiseNet.sample_neighbors`), so inputs and outputs are those of
:meth:`DenoiseNet.predict` and agree with eager torch to float round-off. Measured on two
threads it runs the network several times faster than eager torch and degrades far less when
the cores are shared with the odometry (``scripts/bench_denoise.py`` prints both).
"""

from __future__ import annotations

import io
import warnings

import numpy as np
import torch
from torch import nn

from dlc.errors import ConfigError
from dlc.models.denoise_net import DenoiseNet, point_visibility

OUTPUTS = ("points", "disp", "normal", "logit")


class _Outputs(nn.Module):
    """The network's dict output as a tuple (ONNX graphs return sequences)."""

    def __init__(self, model: DenoiseNet):
        super().__init__()
        self.model = model

    def forward(self, xyz, intensity, query, nbr_small, nbr_large, counts, visibility):
        out = self.model(xyz, intensity, query, nbr_small, nbr_large, counts, visibility)
        return tuple(out[k] for k in OUTPUTS)


class OnnxDenoiseNet:
    """A D-Net exported to ONNX and run by an ONNX Runtime CPU session.

    Args:
        model: the trained network (eval mode; fp32).
        threads: intra-op threads of the session (None: torch's current thread count).
    """

    def __init__(self, model: DenoiseNet, threads: int | None = None):
        try:
            import onnxruntime as ort
        except ImportError as exc:  # a declared dependency; a broken install says so
            raise ConfigError(
                "denoiser.runtime=onnxruntime needs the onnxruntime package (pip install"
                " onnxruntime), or set denoiser.runtime=torch"
            ) from exc
        self.model = model.eval().float().cpu()
        graph = self._export()
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads or torch.get_num_threads())
        opts.inter_op_num_threads = 1
        # no busy-waiting between calls: the denoiser shares the cores with the odometry
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        self.session = ort.InferenceSession(graph, opts, providers=["CPUExecutionProvider"])
        self.inputs = {i.name for i in self.session.get_inputs()}  # unused ones are pruned

    def _export(self) -> bytes:
        """The network as an ONNX graph with dynamic cloud and query sizes."""
        n, k_s, k_l = 64, self.model.cfg.k_small, self.model.cfg.k_large
        gen = torch.Generator().manual_seed(0)
        example = (
            torch.randn(n, 3, generator=gen) * 5,
            torch.rand(n, generator=gen),
            torch.arange(n),
            torch.randint(0, n, (n, k_s), generator=gen),
            torch.randint(0, n, (n, k_l), generator=gen),
            torch.randint(1, 48, (n, 2), generator=gen),
            torch.rand(n, generator=gen),
        )
        names = ["xyz", "intensity", "query", "nbr_small", "nbr_large", "counts", "visibility"]
        axes = {"xyz": {0: "cloud"}, "intensity": {0: "cloud"}, "visibility": {0: "cloud"},
                **{k: {0: "queries"} for k in names[2:6]},
                **{k: {0: "queries"} for k in OUTPUTS}}  # fmt: skip
        buf = io.BytesIO()
        with warnings.catch_warnings():  # the exporter's notes on the LSTM's batch size
            warnings.simplefilter("ignore")
            torch.onnx.export(_Outputs(self.model), example, buf, dynamo=False, input_names=names,
                              output_names=list(OUTPUTS), dynamic_axes=axes)  # fmt: skip
        return buf.getvalue()

    def predict(self, points: np.ndarray, neighbors: tuple[np.ndarray, ...],
                chunk: int = 16384) -> dict[str, np.ndarray]:  # fmt: skip
        """Like :meth:`DenoiseNet.predict` for a ``(N, 3|4)`` cloud (metres, sensor frame
        [, intensity in [0, 1]]) and its sampled ``neighbors`` (small, large, counts)."""
        pts = np.asarray(points, dtype=np.float32)
        n = len(pts)
        xyz = np.ascontiguousarray(pts[:, :3])
        inten = pts[:, 3].copy() if pts.shape[1] > 3 else np.zeros(n, np.float32)
        small, large, counts = (np.ascontiguousarray(a, dtype=np.int64) for a in neighbors)
        vis = point_visibility(self.model.cfg, xyz)
        parts: dict[str, list[np.ndarray]] = {k: [] for k in OUTPUTS}
        for start in range(0, n, chunk):
            sl = slice(start, min(start + chunk, n))
            feed = {"xyz": xyz, "intensity": inten, "query": np.arange(sl.start, sl.stop),
                    "nbr_small": small[sl], "nbr_large": large[sl],
                    "counts": counts[sl], "visibility": vis}  # fmt: skip
            feed = {k: v for k, v in feed.items() if k in self.inputs}
            for k, v in zip(OUTPUTS, self.session.run(list(OUTPUTS), feed), strict=True):
                parts[k].append(v)
        return {k: np.concatenate(v).astype(np.float32) for k, v in parts.items()}
