"""The D-Net training task (``python train.py denoise``): model + losses + patch datasets."""

from __future__ import annotations

import numpy as np
import torch

from dlc.losses.denoise import DenoiseLoss
from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig
from dlc.train.denoise_data import DenoiseData
from dlc.train.task import Task, TaskSetup

#: RGB of the TensorBoard point clouds: clean / noise (label), kept / removed (prediction)
MESH_COLORS = {False: (154, 154, 154), True: (224, 32, 27)}
#: three.js material of those point clouds (point size in metres)
MESH_CONFIG = {"material": {"cls": "PointsMaterial", "size": 0.05}}


def flatten_views(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """``(B, V, ...)`` -> ``(B*V, ...)`` patches."""
    return {k: v.reshape(-1, *v.shape[2:]) for k, v in batch.items()}


class DenoiseTask(Task):
    """D-Net + :class:`DenoiseLoss`; validation reports the loss terms, outlier
    precision/recall/F1 at logit 0 and the inlier Chamfer distance (metres)."""

    monitor = "loss"
    monitor_mode = "min"
    model_name = "DenoiseNet"

    def __init__(self, model: DenoiseNet, loss: DenoiseLoss):
        super().__init__()
        self.model = model
        self.loss = loss
        self._last_batch: dict | None = None

    def model_config(self) -> dict:
        return self.model.config_dict()

    def run(self, batch: dict[str, torch.Tensor]) -> tuple[dict, dict]:
        b = flatten_views(batch)
        p, c, _ = b["xyz"].shape
        q = b["nbr_small"].shape[1]
        offset = (torch.arange(p, device=b["xyz"].device) * c)[:, None]
        query = (offset + torch.arange(q, device=offset.device)).reshape(-1)
        out = self.model(
            b["xyz"].reshape(-1, 3),
            b["intensity"].reshape(-1),
            query,
            (b["nbr_small"] + offset[:, :, None]).reshape(-1, b["nbr_small"].shape[-1]),
            (b["nbr_large"] + offset[:, :, None]).reshape(-1, b["nbr_large"].shape[-1]),
            b["counts"].reshape(-1, b["counts"].shape[-1]),
            b["visibility"].reshape(-1) if "visibility" in b else None,
        )
        out = {k: v.reshape(p, q, *v.shape[1:]) for k, v in out.items()}
        return out, b

    def training_step(self, batch):
        out, b = self.run(batch)
        return self.loss(out, b)

    def validation_step(self, batch) -> dict[str, float]:
        out, b = self.run(batch)
        terms = self.loss(out, b)
        pred = out["logit"] > 0
        truth = b["noise"] > 0.5
        tp = float((pred & truth).sum())
        fp = float((pred & ~truth).sum())
        fn = float((~pred & truth).sum())
        prec = tp / max(tp + fp, 1.0)
        rec = tp / max(tp + fn, 1.0)
        d = torch.cdist(out["points"].float(), b["gt"].float())
        d = d.masked_fill(~b["gt_mask"][:, None, :].bool(), float("inf"))
        keep = ~pred & truth.logical_not()
        chamfer = float(d.min(2).values[keep].mean()) if keep.any() else 0.0
        self._last_batch = {k: v[:1].detach().cpu() for k, v in out.items()}
        self._last_batch["xyz"] = (
            b["xyz"][:1, :q].detach().cpu() if (q := out["points"].shape[1]) else None
        )
        self._last_batch["noise"] = b["noise"][:1].detach().cpu()
        return {**{k: float(v) for k, v in terms.items()}, "precision": prec, "recall": rec,
                "f1": 2 * prec * rec / max(prec + rec, 1e-9), "chamfer_m": chamfer}  # fmt: skip

    def log_images(self, writer, step: int) -> None:
        """Top view of one validation patch: input coloured by label, output by prediction."""
        if self._last_batch is None:
            return
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        lb = self._last_batch
        xyz = lb["xyz"][0].numpy()
        pts = lb["points"][0].numpy()
        fig, ax = plt.subplots(1, 2, figsize=(8, 4), dpi=80)
        ax[0].scatter(xyz[:, 0], xyz[:, 1], s=2, c=lb["noise"][0].numpy(), cmap="coolwarm")
        ax[0].set_title("input (red: noise label)")
        ax[1].scatter(pts[:, 0], pts[:, 1], s=2, c=(lb["logit"][0] > 0).numpy(), cmap="coolwarm")
        ax[1].set_title("output (red: predicted outlier)")
        for a in ax:
            a.set_aspect("equal")
        fig.tight_layout()
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        plt.close(fig)
        writer.add_image("val/patch", img, step, dataformats="HWC")
        self.log_meshes(writer, step)

    def log_meshes(self, writer, step: int) -> None:
        """The same validation patch as 3-D point clouds (TensorBoard's mesh tab):
        ``val/patch_label`` the input query points, red where the noise label is set, and
        ``val/patch_output`` D-Net's output points, red where it predicts an outlier."""
        lb = self._last_batch
        palette = torch.tensor([MESH_COLORS[False], MESH_COLORS[True]], dtype=torch.uint8)
        clouds = {
            "val/patch_label": (lb["xyz"], lb["noise"] > 0.5),
            "val/patch_output": (lb["points"], lb["logit"] > 0),
        }
        for tag, (xyz, red) in clouds.items():
            colors = palette[red.reshape(1, -1).long()]
            writer.add_mesh(tag, vertices=xyz.float().reshape(1, -1, 3), colors=colors,
                            global_step=step, config_dict=MESH_CONFIG)  # fmt: skip


def make_denoise_task(
    model: DenoiseNetConfig, loss: DenoiseLoss, data: DenoiseData, seed: int
) -> TaskSetup:
    """The task builder of ``configs/train/denoise/train.yaml``: D-Net (initialised under
    ``torch.manual_seed(seed)``), its loss, and the training / validation patches."""
    torch.manual_seed(int(seed))
    net = DenoiseNet(model)
    train, val = data.datasets(model, seed=int(seed))
    return TaskSetup(DenoiseTask(net, loss), train, val)
